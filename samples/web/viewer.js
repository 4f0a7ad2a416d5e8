// samples/web/viewer.js: the page around the WebAssembly runtime (web_main.cpp). It reads the asset
// with HTTP range requests: the first 64 bytes, then the prefix the open needs (the section table,
// the small sections: ibvrw_prefix_needed says how much), then, every frame, the key views the
// camera blends (nearest first) and, when those are in, the others in the background. A server
// that ignores ranges sends the whole file at the first request; everything else is the same.
// The page contract (URL parameters, `ibvr: ready`) is in ../shared/CONTRACT.md, "The web viewer".
'use strict';

(async function main() {
  const $ = (id) => document.getElementById(id);
  const params = new URLSearchParams(location.search);
  const canvas = $('ibvr-canvas');
  const showMessage = (text) => { $('message').textContent = text; };
  const fail = (text) => {
    showMessage(text);
    document.title = 'ibvr: error';
  };

  const triple = (name, fallback) => {
    const s = params.get(name);
    if (s === null) return fallback;
    const v = s.split(',').map(Number);
    if (v.length !== 3 || v.some((x) => !Number.isFinite(x))) throw new Error(`${name}: expected X,Y,Z, got "${s}"`);
    return v;
  };
  let size = [512, 512], background = [0, 0, 0], eyeParam, atParam, upParam, fovParam;
  try {
    const s = params.get('size');
    if (s !== null) {
      const m = /^(\d+)x(\d+)$/.exec(s);
      if (!m || +m[1] < 1 || +m[2] < 1 || +m[1] > 8192 || +m[2] > 8192) throw new Error(`size: expected WxH, got "${s}"`);
      size = [+m[1], +m[2]];
    }
    background = triple('background', background);
    eyeParam = triple('eye', null);
    atParam = triple('at', null);
    upParam = triple('up', null);
    fovParam = params.has('fov') ? Number(params.get('fov')) : null;
    if (fovParam !== null && !(fovParam > 0 && fovParam < 180)) throw new Error('fov: expected degrees in (0, 180)');
  } catch (e) {
    fail(String(e.message || e));
    return;
  }
  canvas.width = size[0];
  canvas.height = size[1];
  canvas.style.width = size[0] + 'px';
  canvas.style.height = size[1] + 'px';

  let M;
  try {
    M = await createIbvr();
  } catch (e) {
    fail('cannot start the WebAssembly module: ' + e);
    return;
  }
  const cstr = (s) => {
    const n = M.lengthBytesUTF8(s) + 1, p = M._malloc(n);
    M.stringToUTF8(s, p, n);
    return p;
  };
  const lastError = () => M.UTF8ToString(M._ibvrw_error());

  // ---- The asset's bytes -------------------------------------------------------------------
  let total = 0, ranges = true, fetchedBytes = 0, storeBase = 0, url = null, viewCount = 0;
  let fetchedViews = null;  // per view: 0 not fetched, 1 in flight, 2 fetched, 3 given up
  let inflight = 0, fetchFailures = null;

  const put = (offset, data) => {  // bytes into the store, then marked loaded
    M.HEAPU8.set(new Uint8Array(data), storeBase + offset);
    M._ibvrw_loaded(offset, data.byteLength);
  };
  async function fetchRange(start, end) {  // [start, end)
    const r = await fetch(url, { headers: { Range: `bytes=${start}-${end - 1}` } });
    if (r.status !== 206) throw new Error(`${url}: bytes ${start}-${end - 1}: HTTP ${r.status}`);
    const data = await r.arrayBuffer();
    if (data.byteLength !== end - start)
      throw new Error(`${url}: bytes ${start}-${end - 1}: got ${data.byteLength} bytes (truncated download?)`);
    fetchedBytes += data.byteLength;
    return data;
  }
  async function openUrl(u) {
    url = u;
    const r = await fetch(url, { headers: { Range: 'bytes=0-63' } });
    if (!r.ok) throw new Error(`${url}: HTTP ${r.status} ${r.statusText}`);
    let first = await r.arrayBuffer();
    fetchedBytes += first.byteLength;
    if (r.status === 206) {
      const m = /\/(\d+)\s*$/.exec(r.headers.get('Content-Range') || '');
      if (!m) throw new Error(`${url}: the server's range reply has no total size (Content-Range)`);
      total = Number(m[1]);
    } else {  // the server ignores ranges: this is the whole file
      ranges = false;
      total = first.byteLength;
    }
    storeBase = M._ibvrw_store(total);
    put(0, first);
    if (ranges) {
      let have = first.byteLength;
      for (let step = 0; step < 8; ++step) {
        const need = Math.min(M._ibvrw_prefix_needed(have), total);
        if (need < 0) throw new Error(lastError());
        if (need <= have) break;
        const end = Math.min(total, Math.ceil(need / 64) * 64);
        put(have, await fetchRange(have, end));
        have = end;
      }
    }
    openStore(url.split('/').pop() || 'asset.olf');
  }
  function openStore(name) {
    const n = cstr(name), c = cstr('#ibvr-canvas');
    const res = M._ibvrw_open(n, c);
    M._free(n);
    M._free(c);
    if (res !== 0) throw new Error(lastError());
    viewCount = M._ibvrw_view_count();
    fetchedViews = new Uint8Array(viewCount).fill(ranges ? 0 : 2);
    fetchFailures = new Uint8Array(viewCount);
    startCamera();
    requestAnimationFrame(frame);
  }
  const viewRange = (v) => {
    if (!M._ibvrw_range(v)) return null;
    const out = M._ibvrw_range_out() >> 3;
    return [M.HEAPF64[out], M.HEAPF64[out + 1]];
  };
  // One request for views lo..hi, whose frames lie back to back in the file.
  function fetchRun(lo, hi) {
    const first = viewRange(lo), last = viewRange(hi);
    const start = first[0], end = last[0] + last[1];
    for (let v = lo; v <= hi; ++v) fetchedViews[v] = 1;
    ++inflight;
    fetchRange(start, end).then((data) => {
      put(start, data);
      for (let v = lo; v <= hi; ++v) fetchedViews[v] = 2;
    }, (e) => {
      // Tried again by a later frame, three times at most (then the views stay pending).
      for (let v = lo; v <= hi; ++v) fetchedViews[v] = ++fetchFailures[v] < 3 ? 0 : 3;
      showMessage(String(e.message || e));
    }).finally(() => {
      --inflight;
      dirty = true;
    });
  }
  // Starts a request for view v and the views next to it in the file that `take` accepts, up to
  // 4 MiB (fewer, larger requests: each costs a round trip).
  function fetchAround(v, take) {
    const contiguous = (a, b) => {  // a's frame ends where b's begins
      const ra = viewRange(a), rb = viewRange(b);
      return ra && rb && ra[0] + ra[1] === rb[0];
    };
    let lo = v, hi = v, bytes = viewRange(v)[1];
    while (lo > 0 && take(lo - 1) && contiguous(lo - 1, lo) && bytes < 4194304) bytes += viewRange(--lo)[1];
    while (hi + 1 < viewCount && take(hi + 1) && contiguous(hi, hi + 1) && bytes < 4194304) bytes += viewRange(++hi)[1];
    fetchRun(lo, hi);
  }
  // The views this camera blends first, nearest first (with their wanted neighbours in the file);
  // then the rest, a few at a time.
  function schedule() {
    if (!ranges) return;
    const count = M._ibvrw_wanted(), at = M._ibvrw_wanted_views() >> 2;
    const wanted = new Uint8Array(viewCount);
    for (let i = 0; i < count; ++i) wanted[M.HEAPU32[at + i]] = 1;
    let missing = 0;
    for (let i = 0; i < count; ++i) {
      const v = M.HEAPU32[at + i];
      if (fetchedViews[v] === 2) continue;
      ++missing;
      if (fetchedViews[v] === 0 && inflight < 6) fetchAround(v, (u) => wanted[u] && fetchedViews[u] === 0);
    }
    if (missing === 0)
      for (let v = 0; v < viewCount && inflight < 2; ++v)
        if (fetchedViews[v] === 0) fetchAround(v, (u) => fetchedViews[u] === 0);
  }

  // ---- The camera --------------------------------------------------------------------------
  const cam = { eye: [0, 0, 1], at: [0, 0, 0], up: [0, 0, 1], fov: 30 };
  let home = null;
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
  const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const norm = (a) => scale(a, 1 / Math.hypot(a[0], a[1], a[2]));
  const rotate = (v, axis, angle) => {  // Rodrigues
    const k = norm(axis), c = Math.cos(angle), s = Math.sin(angle);
    return add(add(scale(v, c), scale(cross(k, v), s)), scale(k, dot(k, v) * (1 - c)));
  };
  function startCamera() {
    const p = M._ibvrw_camera() >> 3;
    if (eyeParam) {
      cam.eye = eyeParam;
      cam.at = atParam || [0, 0, 0];
      cam.up = upParam || [0, 0, 1];
      cam.fov = fovParam || 30;
    } else {
      M._ibvrw_key_camera(0);
      const h = M.HEAPF64;
      cam.eye = [h[p], h[p + 1], h[p + 2]];
      cam.at = atParam || [h[p + 3], h[p + 4], h[p + 5]];
      cam.up = upParam || [h[p + 6], h[p + 7], h[p + 8]];
      cam.fov = fovParam || h[p + 9];
    }
    home = JSON.parse(JSON.stringify(cam));
  }
  function writeCamera() {
    const p = M._ibvrw_camera() >> 3;
    M.HEAPF64.set([...cam.eye, ...cam.at, ...cam.up, cam.fov, size[0], size[1]], p);
  }
  function orbit(dx, dy) {
    const up = norm(cam.up);
    let off = sub(cam.eye, cam.at);
    off = rotate(off, up, -dx * 0.01);
    const right = cross(off, up);
    const turned = rotate(off, right, dy * 0.01);
    if (Math.abs(dot(norm(turned), up)) < 0.995) off = turned;  // not over the pole
    cam.eye = add(cam.at, off);
    dirty = true;
  }
  function pan(dx, dy) {
    const off = sub(cam.eye, cam.at), dist = Math.hypot(...off);
    const f = norm(scale(off, -1)), right = norm(cross(f, cam.up)), up = cross(right, f);
    const k = 2 * dist * Math.tan(cam.fov * Math.PI / 360) / size[1];
    const move = add(scale(right, -dx * k), scale(up, dy * k));
    cam.eye = add(cam.eye, move);
    cam.at = add(cam.at, move);
    dirty = true;
  }
  function zoom(factor) {
    cam.eye = add(cam.at, scale(sub(cam.eye, cam.at), factor));
    dirty = true;
  }
  let drag = null;
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    canvas.setPointerCapture(e.pointerId);
    drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 };
  });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag || touches.size > 1) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX, drag.y = e.clientY;
    if (drag.pan) pan(dx, dy); else orbit(dx, dy);
  });
  canvas.addEventListener('pointerup', () => { drag = null; });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    zoom(Math.exp(e.deltaY * 0.001));
  }, { passive: false });
  canvas.addEventListener('dblclick', () => {
    if (home) Object.assign(cam, JSON.parse(JSON.stringify(home)));
    dirty = true;
  });
  // Two fingers: pinch to zoom, move together to pan.
  const touches = new Map();
  let pinch = null;
  canvas.addEventListener('touchstart', (e) => {
    for (const t of e.changedTouches) touches.set(t.identifier, [t.clientX, t.clientY]);
    if (touches.size === 2) {
      const [a, b] = [...touches.values()];
      pinch = { d: Math.hypot(a[0] - b[0], a[1] - b[1]), c: [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2] };
    }
  }, { passive: true });
  canvas.addEventListener('touchmove', (e) => {
    for (const t of e.changedTouches) touches.set(t.identifier, [t.clientX, t.clientY]);
    if (touches.size === 2 && pinch) {
      const [a, b] = [...touches.values()];
      const d = Math.hypot(a[0] - b[0], a[1] - b[1]), c = [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2];
      if (d > 0) zoom(pinch.d / d);
      pan(c[0] - pinch.c[0], c[1] - pinch.c[1]);
      pinch = { d, c };
    }
  }, { passive: true });
  const untouch = (e) => {
    for (const t of e.changedTouches) touches.delete(t.identifier);
    if (touches.size < 2) pinch = null;
  };
  canvas.addEventListener('touchend', untouch);
  canvas.addEventListener('touchcancel', untouch);

  // ---- Frames ------------------------------------------------------------------------------
  let dirty = true, ready = false, frames = 0, fpsFrom = performance.now(), fps = 0, shownWarnings = '';
  function frame() {
    if (dirty) {
      dirty = false;
      writeCamera();
      const r = M._ibvrw_draw(background[0], background[1], background[2]);
      ++frames;
      if (r < 0) {
        fail(lastError());
        return;
      }
      if (r === 1 && !ready) {
        ready = true;
        window.ibvrViewer.readyMs = performance.now() - started;
        window.ibvrViewer.readyBytes = fetchedBytes;
        document.title = 'ibvr: ready';
      }
      schedule();
      if (r === 0) dirty = true;  // draw again when pending views arrive (also keeps fps honest)
    }
    const now = performance.now();
    if (now - fpsFrom > 1000) {
      fps = frames * 1000 / (now - fpsFrom);
      frames = 0;
      fpsFrom = now;
    }
    const s = M._ibvrw_stats() >> 3, h = M.HEAPF64;
    let done = 0;
    for (let v = 0; v < viewCount; ++v) done += fetchedViews[v] === 2;
    $('progress').style.width = (viewCount ? 100 * done / viewCount : 100) + '%';
    $('stats').textContent = `${fps.toFixed(1)} fps · views wanted ${h[s]} (pending ${h[s + 1]}) · resident ${h[s + 3]}` +
      ` · fetched ${done}/${viewCount} views, ${(fetchedBytes / 1048576).toFixed(2)} of ${(total / 1048576).toFixed(2)} MiB` +
      (ranges ? '' : ' (server without ranges: whole file)') + (h[s + 5] ? ` · ${h[s + 5]} views left out` : '');
    const w = M.UTF8ToString(M._ibvrw_warnings());
    if (w !== shownWarnings) {
      shownWarnings = w;
      showMessage(w);
    }
    requestAnimationFrame(frame);
  }

  // For tests and benchmarks: when the first complete frame came and what had been fetched by
  // then, and drawFrames(n), which draws n frames back to back (orbiting a little each, finished
  // with a pixel read) and returns the milliseconds per frame.
  const started = performance.now();
  window.ibvrViewer = {
    readyMs: null, readyBytes: null,
    get totalBytes() { return total; },
    get fetchedBytes() { return fetchedBytes; },
    drawFrames(n) {
      const gl = canvas.getContext('webgl2'), px = new Uint8Array(4);
      const t0 = performance.now();
      for (let i = 0; i < n; ++i) {
        orbit(2, 0);
        writeCamera();
        M._ibvrw_draw(background[0], background[1], background[2]);
        gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);  // waits for the frame
      }
      for (let i = 0; i < n; ++i) orbit(-2, 0);
      dirty = true;
      return (performance.now() - t0) / n;
    },
  };

  // ---- Local files ---------------------------------------------------------------------------
  async function openFile(file) {
    try {
      const data = await file.arrayBuffer();
      ranges = false;
      total = data.byteLength;
      fetchedBytes = total;
      storeBase = M._ibvrw_store(total);
      put(0, data);
      ready = false;
      document.title = 'ibvr';
      showMessage('');
      openStore(file.name);
    } catch (e) {
      fail(`${file.name}: ${e.message || e}`);
    }
  }
  $('file').addEventListener('change', (e) => { if (e.target.files[0]) openFile(e.target.files[0]); });
  const drop = $('drop');
  drop.addEventListener('dragover', (e) => { e.preventDefault(); drop.classList.add('over'); });
  drop.addEventListener('dragleave', () => drop.classList.remove('over'));
  drop.addEventListener('drop', (e) => {
    e.preventDefault();
    drop.classList.remove('over');
    if (e.dataTransfer.files[0]) openFile(e.dataTransfer.files[0]);
  });

  const asset = params.get('asset');
  if (asset) {
    try {
      await openUrl(new URL(asset, location.href).href);
    } catch (e) {
      fail(String(e.message || e));
    }
  }
})();
