// samples/web/ibvr-web.mjs: the embeddable web viewer (the npm package's module; the page,
// viewer.js, is built on it). One IbvrViewer draws one asset into one canvas with the runtime
// compiled to WebAssembly (ibvr.js + ibvr.wasm, a module instance of its own), as samples/embed
// does natively: open from a URL or an ArrayBuffer, set the camera, draw, dispose. Types: ibvr-web.d.ts.
//
// Streaming: open(url) reads the first 64 bytes, then the prefix the runtime's open needs
// (ibvr_asset_open_prefix: the section table, the small sections); every draw() then asks the
// runtime which key views the camera blends and fetches those not fetched yet, most important
// first, a request extended over the wanted views next to it in the file (the first ones up to
// 256 KiB, doubling up to 4 MiB; 6 in flight), and, once a frame's views are all in, the others in the background (2 in flight). Views
// not fetched yet are drawn from the nearest resident one; `onupdate` is called when bytes arrive,
// so that the host draws again. A server that ignores ranges sends the whole file at once.
import createIbvr from './ibvr.js';

const kMaxRun = 4 << 20;

export class IbvrViewer {
  // Opens `source` (a URL string or URL, or an ArrayBuffer holding a whole .olf) for drawing into
  // `canvas`. Rejects with an Error whose message names the asset and the problem.
  static async open(canvas, source, options = {}) {
    const k = options.viewsPerVertex ?? 4;
    if (!Number.isInteger(k) || k < 1 || k > 4) throw new Error(`viewsPerVertex: an integer 1..4, not ${k}`);
    const v = new IbvrViewer(canvas, options);
    v._viewsPerVertex = k;
    v.M = await createIbvr(options.moduleOptions || {});
    if (source instanceof ArrayBuffer) {
      v._openBuffer(source, options.name || 'asset.olf');
    } else {
      await v._openUrl(new URL(String(source), typeof location !== 'undefined' ? location.href : undefined).href);
    }
    return v;
  }

  constructor(canvas, options) {
    this.canvas = canvas;
    this.onupdate = options.onupdate || null;  // called when fetched bytes arrive (draw again)
    this.url = null;
    this.ranges = true;
    this.totalBytes = 0;
    this.fetchedBytes = 0;
    this.viewCount = 0;
    this.warnings = '';
    this.fetchError = '';
    this._inflight = 0;
    this._requests = 0;
    this._disposed = false;
    this.camera = { eye: [0, 0, 1], at: [0, 0, 0], up: [0, 0, 1], fov: 30 };
    this._viewsPerVertex = 4;
  }
  // The key views blended per vertex (the open option viewsPerVertex).
  get viewsPerVertex() { return this._viewsPerVertex; }

  // ---- The asset's bytes ----
  _put(offset, data) {
    this.M.HEAPU8.set(new Uint8Array(data), this._base + offset);
    this.M._ibvrw_loaded(offset, data.byteLength);
  }
  _error() { return this.M.UTF8ToString(this.M._ibvrw_error()); }
  async _fetchRange(start, end) {  // [start, end)
    const r = await fetch(this.url, { headers: { Range: `bytes=${start}-${end - 1}` } });
    if (r.status !== 206) throw new Error(`${this.url}: bytes ${start}-${end - 1}: HTTP ${r.status}`);
    const data = await r.arrayBuffer();
    if (data.byteLength !== end - start)
      throw new Error(`${this.url}: bytes ${start}-${end - 1}: got ${data.byteLength} bytes (truncated download?)`);
    this.fetchedBytes += data.byteLength;
    return data;
  }
  async _openUrl(url) {
    this.url = url;
    const r = await fetch(url, { headers: { Range: 'bytes=0-63' } });
    if (!r.ok) throw new Error(`${url}: HTTP ${r.status} ${r.statusText}`);
    const first = await r.arrayBuffer();
    this.fetchedBytes += first.byteLength;
    if (r.status === 206) {
      const m = /\/(\d+)\s*$/.exec(r.headers.get('Content-Range') || '');
      if (!m) throw new Error(`${url}: the server's range reply has no total size (Content-Range)`);
      this.totalBytes = Number(m[1]);
    } else {  // the server ignores ranges: this is the whole file
      this.ranges = false;
      this.totalBytes = first.byteLength;
    }
    this._base = this.M._ibvrw_store(this.totalBytes);
    if (!this._base) throw new Error(`${url}: ${this._error()}`);
    this._put(0, first);
    if (this.ranges) {
      let have = first.byteLength;
      for (let step = 0; step < 8; ++step) {
        const need = Math.min(this.M._ibvrw_prefix_needed(have), this.totalBytes);
        if (need < 0) throw new Error(this._error());
        if (need <= have) break;
        const end = Math.min(this.totalBytes, Math.ceil(need / 64) * 64);
        this._put(have, await this._fetchRange(have, end));
        have = end;
      }
    }
    this._openStore(url.split('/').pop() || 'asset.olf');
  }
  _openBuffer(buffer, name) {
    this.ranges = false;
    this.totalBytes = this.fetchedBytes = buffer.byteLength;
    this._base = this.M._ibvrw_store(this.totalBytes);
    if (!this._base) throw new Error(`${name}: ${this._error()}`);
    this._put(0, buffer);
    this._openStore(name);
  }
  _openStore(name) {
    const M = this.M, cstr = (s) => {
      const n = M.lengthBytesUTF8(s) + 1, p = M._malloc(n);
      M.stringToUTF8(s, p, n);
      return p;
    };
    // The canvas by reference (Emscripten's special targets), so it need not be in the document.
    M.specialHTMLTargets['!ibvr-canvas'] = this.canvas;
    const n = cstr(name), c = cstr('!ibvr-canvas');
    const res = M._ibvrw_open(n, c, this._viewsPerVertex);
    M._free(n);
    M._free(c);
    if (res !== 0) throw new Error(this._error());
    this.viewCount = M._ibvrw_view_count();
    this._fetched = new Uint8Array(this.viewCount).fill(this.ranges ? 0 : 2);  // 0 no, 1 in flight, 2 yes, 3 given up
    this._failures = new Uint8Array(this.viewCount);
    const key = this.keyCamera(0);
    if (key) this.camera = key;
  }
  _range(v) {
    if (!this.M._ibvrw_range(v)) return null;
    const out = this.M._ibvrw_range_out() >> 3;
    return [this.M.HEAPF64[out], this.M.HEAPF64[out + 1]];
  }
  _fetchRun(lo, hi) {
    const first = this._range(lo), last = this._range(hi);
    const start = first[0], end = last[0] + last[1];
    for (let v = lo; v <= hi; ++v) this._fetched[v] = 1;
    ++this._inflight;
    this._fetchRange(start, end).then((data) => {
      if (this._disposed) return;
      this._put(start, data);
      for (let v = lo; v <= hi; ++v) this._fetched[v] = 2;
    }, (e) => {
      // Tried again by a later draw, three times at most (then the views stay pending).
      for (let v = lo; v <= hi; ++v) this._fetched[v] = ++this._failures[v] < 3 ? 0 : 3;
      this.fetchError = String(e.message || e);
    }).finally(() => {
      --this._inflight;
      if (!this._disposed && this.onupdate) this.onupdate();
    });
  }
  _fetchAround(v, take) {
    const contiguous = (a, b) => {
      const ra = this._range(a), rb = this._range(b);
      return ra && rb && ra[0] + ra[1] === rb[0];
    };
    // The first requests small (the first image comes after one round trip of little data), then
    // doubling up to kMaxRun.
    const cap = Math.min(kMaxRun, (256 << 10) * 2 ** Math.min(this._requests++, 8));
    let lo = v, hi = v, bytes = this._range(v)[1];
    while (lo > 0 && take(lo - 1) && contiguous(lo - 1, lo) && bytes < cap) bytes += this._range(--lo)[1];
    while (hi + 1 < this.viewCount && take(hi + 1) && contiguous(hi, hi + 1) && bytes < cap)
      bytes += this._range(++hi)[1];
    this._fetchRun(lo, hi);
  }
  _schedule() {
    if (!this.ranges) return;
    const M = this.M, count = M._ibvrw_wanted(), at = M._ibvrw_wanted_views() >> 2;
    const wanted = new Uint8Array(this.viewCount);
    for (let i = 0; i < count; ++i) wanted[M.HEAPU32[at + i]] = 1;
    let missing = 0;
    for (let i = 0; i < count; ++i) {
      const v = M.HEAPU32[at + i];
      if (this._fetched[v] === 2) continue;
      ++missing;
      if (this._fetched[v] === 0 && this._inflight < 6)
        this._fetchAround(v, (u) => wanted[u] && this._fetched[u] === 0);
    }
    if (missing === 0)
      for (let v = 0; v < this.viewCount && this._inflight < 2; ++v)
        if (this._fetched[v] === 0) this._fetchAround(v, (u) => this._fetched[u] === 0);
  }

  // ---- Camera and drawing ----
  // Key camera `index` as {eye, at, up, fov}, or null.
  keyCamera(index) {
    const M = this.M;
    if (!M._ibvrw_key_camera(index)) return null;
    const p = M._ibvrw_camera() >> 3, h = M.HEAPF64;
    return { eye: [h[p], h[p + 1], h[p + 2]], at: [h[p + 3], h[p + 4], h[p + 5]], up: [h[p + 6], h[p + 7], h[p + 8]],
             fov: h[p + 9] };
  }
  setCamera(camera) { this.camera = { ...this.camera, ...camera }; }
  // The key-view lookups of the next draws: 'linear' (bilinear, the default) or 'cubic'
  // (Catmull-Rom bicubic, IBVR_DRAW_CUBIC: sharper between key-view texels, more work per pixel).
  setFilter(filter) {
    if (this._disposed) throw new Error('IbvrViewer: disposed');
    if (filter !== 'linear' && filter !== 'cubic') throw new Error(`filter: 'linear' or 'cubic', not ${filter}`);
    this.M._ibvrw_set_filter(filter === 'cubic' ? 1 : 0);
  }
  // Draws at the camera into the whole canvas over `background` (R, G, B in 0..1) and fetches the
  // views it blends that are not here yet. True when the frame used every view it wanted.
  draw(background = [0, 0, 0]) {
    if (this._disposed) throw new Error('IbvrViewer: disposed');
    const M = this.M, c = this.camera;
    M.HEAPF64.set([...c.eye, ...c.at, ...c.up, c.fov, this.canvas.width, this.canvas.height], M._ibvrw_camera() >> 3);
    const r = M._ibvrw_draw(background[0], background[1], background[2]);
    if (r < 0) throw new Error(this._error());
    this._schedule();
    this.warnings = M.UTF8ToString(M._ibvrw_warnings());
    return r === 1;
  }
  // The last draw's numbers, and what has been fetched.
  stats() {
    const s = this.M._ibvrw_stats() >> 3, h = this.M.HEAPF64;
    let fetched = 0;
    for (let v = 0; v < this.viewCount; ++v) fetched += this._fetched[v] === 2;
    return { viewsWanted: h[s], viewsPending: h[s + 1], viewsMissing: h[s + 2], residentViews: h[s + 3],
             uploads: h[s + 4], failedViews: h[s + 5], textureBytes: h[s + 6], viewCount: this.viewCount,
             viewsFetched: fetched, fetchedBytes: this.fetchedBytes, totalBytes: this.totalBytes, ranges: this.ranges };
  }
  // Box of the proxy: {min: [x, y, z], max: [x, y, z]}.
  bounds() {
    const p = this.M._ibvrw_bounds() >> 2, f = this.M.HEAPF32;
    return { min: [f[p], f[p + 1], f[p + 2]], max: [f[p + 3], f[p + 4], f[p + 5]] };
  }
  // Frees the renderer, the asset and the module's memory; the canvas keeps its last image.
  dispose() {
    if (this._disposed) return;
    this._disposed = true;
    this.M._ibvrw_close();
    this.M = null;
  }
}
