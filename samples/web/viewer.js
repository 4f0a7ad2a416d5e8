// samples/web/viewer.js: the page (index.html) around the embeddable viewer (ibvr-web.mjs, which
// streams the asset with range requests and draws it with the WebAssembly runtime): the contract's
// URL parameters (docs/cli.md, "The web viewer"; also filter=linear|cubic and views-per-vertex=1..4),
// `ibvr: ready` after the first complete frame, orbit/pan/zoom by mouse and touch, a file picker and
// drop zone, a progress bar and a stats line.
import { IbvrViewer } from './ibvr-web.mjs';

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
let size = [512, 512], background = [0, 0, 0], eyeParam, atParam, upParam, fovParam, filterParam, viewsParam;  // undefined: the module's default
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
  filterParam = params.get('filter') ?? 'linear';
  if (filterParam !== 'linear' && filterParam !== 'cubic') throw new Error(`filter: expected linear or cubic, got "${filterParam}"`);
  const k = params.get('views-per-vertex');
  if (k !== null) {
    if (!/^[1-4]$/.test(k)) throw new Error(`views-per-vertex: expected 1, 2, 3 or 4, got "${k}"`);
    viewsParam = +k;
  }
} catch (e) {
  fail(String(e.message || e));
  throw e;
}
canvas.width = size[0];
canvas.height = size[1];
canvas.style.width = size[0] + 'px';
canvas.style.height = size[1] + 'px';

let viewer = null, home = null, dirty = true, ready = false;
const started = performance.now();
// For tests and benchmarks: when the first frame showing the light field and the first complete
// frame came, and what had been fetched by then,
// and drawFrames(n), which draws n frames back to back (orbiting a little each, finished with a
// pixel read) and returns the milliseconds per frame.
window.ibvrViewer = {
  readyMs: null, readyBytes: null, firstImageMs: null, firstImageBytes: null,
  get totalBytes() { return viewer ? viewer.totalBytes : 0; },
  get fetchedBytes() { return viewer ? viewer.fetchedBytes : 0; },
  drawFrames(n) {
    const gl = canvas.getContext('webgl2'), px = new Uint8Array(4);
    const t0 = performance.now();
    for (let i = 0; i < n; ++i) {
      orbit(2, 0);
      viewer.draw(background);
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);  // waits for the frame
    }
    for (let i = 0; i < n; ++i) orbit(-2, 0);
    dirty = true;
    return (performance.now() - t0) / n;
  },
};

function start(v) {
  viewer = v;
  viewer.onupdate = () => { dirty = true; };
  viewer.setFilter(filterParam);
  const key = viewer.camera;
  viewer.setCamera(eyeParam ? { eye: eyeParam, at: atParam || [0, 0, 0], up: upParam || [0, 0, 1], fov: fovParam || 30 }
                            : { eye: key.eye, at: atParam || key.at, up: upParam || key.up, fov: fovParam || key.fov });
  home = JSON.parse(JSON.stringify(viewer.camera));
  ready = false;
  dirty = true;
  requestAnimationFrame(frame);
}

// ---- The camera ----------------------------------------------------------------------------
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
function orbit(dx, dy) {
  if (!viewer) return;
  const cam = viewer.camera, up = norm(cam.up);
  let off = sub(cam.eye, cam.at);
  off = rotate(off, up, -dx * 0.01);
  const turned = rotate(off, cross(off, up), dy * 0.01);
  if (Math.abs(dot(norm(turned), up)) < 0.995) off = turned;  // not over the pole
  viewer.setCamera({ eye: add(cam.at, off) });
  dirty = true;
}
function pan(dx, dy) {
  if (!viewer) return;
  const cam = viewer.camera, off = sub(cam.eye, cam.at), dist = Math.hypot(...off);
  const f = norm(scale(off, -1)), right = norm(cross(f, cam.up)), up = cross(right, f);
  const k = 2 * dist * Math.tan(cam.fov * Math.PI / 360) / size[1];
  const move = add(scale(right, -dx * k), scale(up, dy * k));
  viewer.setCamera({ eye: add(cam.eye, move), at: add(cam.at, move) });
  dirty = true;
}
function zoom(factor) {
  if (!viewer) return;
  const cam = viewer.camera;
  viewer.setCamera({ eye: add(cam.at, scale(sub(cam.eye, cam.at), factor)) });
  dirty = true;
}
let drag = null;
const touches = new Map();
let pinch = null;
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
  if (viewer && home) viewer.setCamera(JSON.parse(JSON.stringify(home)));
  dirty = true;
});
// Two fingers: pinch to zoom, move together to pan.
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

// ---- Frames ----------------------------------------------------------------------------------
let frames = 0, fpsFrom = performance.now(), fps = 0, shown = '';
function frame() {
  if (!viewer) return;
  if (dirty) {
    dirty = false;
    let complete;
    try {
      complete = viewer.draw(background);
    } catch (e) {
      fail(String(e.message || e));
      return;
    }
    ++frames;
    if (window.ibvrViewer.firstImageMs === null && viewer.stats().residentViews > 0) {
      window.ibvrViewer.firstImageMs = performance.now() - started;  // the first frame that shows the light field
      window.ibvrViewer.firstImageBytes = viewer.fetchedBytes;
    }
    if (complete && !ready) {
      ready = true;
      window.ibvrViewer.readyMs = performance.now() - started;
      window.ibvrViewer.readyBytes = viewer.fetchedBytes;
      document.title = 'ibvr: ready';
    }
    // An incomplete frame is drawn again when pending views arrive (onupdate), not every frame.
  }
  const now = performance.now();
  if (now - fpsFrom > 1000) {
    fps = frames * 1000 / (now - fpsFrom);
    frames = 0;
    fpsFrom = now;
  }
  const s = viewer.stats();
  $('progress').style.width = (s.viewCount ? 100 * s.viewsFetched / s.viewCount : 100) + '%';
  $('stats').textContent = `${fps.toFixed(1)} fps · views wanted ${s.viewsWanted} (pending ${s.viewsPending})` +
    ` · resident ${s.residentViews} · fetched ${s.viewsFetched}/${s.viewCount} views,` +
    ` ${(s.fetchedBytes / 1048576).toFixed(2)} of ${(s.totalBytes / 1048576).toFixed(2)} MiB` +
    (s.ranges ? '' : ' (whole file)') + (s.failedViews ? ` · ${s.failedViews} views left out` : '');
  const text = [viewer.warnings, viewer.fetchError].filter((x) => x).join('\n');
  if (text !== shown) {
    shown = text;
    showMessage(text);
  }
  requestAnimationFrame(frame);
}

// ---- Opening ---------------------------------------------------------------------------------
async function openSource(source, name) {
  if (viewer) viewer.dispose();
  viewer = null;
  document.title = 'ibvr';
  showMessage('');
  try {
    start(await IbvrViewer.open(canvas, source, { name, viewsPerVertex: viewsParam }));
  } catch (e) {
    fail(String(e.message || e));
  }
}
async function openFile(file) {
  try {
    await openSource(await file.arrayBuffer(), file.name);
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
if (asset) openSource(asset, asset.split('/').pop());
