// tests/web/web_test.mjs: drives Debian's Chromium headless (software WebGL2: SwiftShader) through
// playwright-core against the web viewer served on 127.0.0.1 (tests/web/run.sh starts the servers),
// and writes what it saw as JSON: per case the page title, message, stats line, the bytes fetched
// before the first complete frame, and the canvas as a PNG. run.sh checks the results.
//   node web_test.mjs OUT_DIR RANGE_PORT NORANGE_PORT QUERY QUERY_4VIEWS QUERY_FAR QUERY_FITTED [FPS_QUERY]
// (QUERY_4VIEWS: the camera of the views-per-vertex cases; QUERY_FAR: a small canvas far away;
// QUERY_FITTED: an asset with fitted key views, signed texels)
import { chromium } from 'playwright-core';
import fs from 'fs';

const [outDir, rangePort, noRangePort, query, query4, queryFar, queryFitted, fpsQuery] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: process.env.IBVR_CHROMIUM || '/usr/bin/chromium', headless: true,
  args: ['--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist', '--no-sandbox'],
});
const results = {};
async function run(name, port, q, { pixels = true, fps = false, html = 'index.html', canvasId = 'ibvr-canvas' } = {}) {
  const page = await browser.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  const t0 = Date.now();
  await page.goto(`http://127.0.0.1:${port}/${html}?${q}`);
  let timedOut = false;
  try {
    await page.waitForFunction(() => document.title.startsWith('ibvr: '), null, { timeout: 120000 });
  } catch (e) {
    timedOut = true;
  }
  const r = {
    title: await page.title(), ms: Date.now() - t0, timedOut, errors,
    message: await page.textContent('#message'), stats: (await page.$('#stats')) ? await page.textContent('#stats') : '',
    viewer: await page.evaluate(() => window.ibvrViewer ? {
      readyMs: window.ibvrViewer.readyMs, readyBytes: window.ibvrViewer.readyBytes,
      firstImageMs: window.ibvrViewer.firstImageMs, firstImageBytes: window.ibvrViewer.firstImageBytes,
      totalBytes: window.ibvrViewer.totalBytes, fetchedBytes: window.ibvrViewer.fetchedBytes } : null),
  };
  if (pixels && r.title === 'ibvr: ready') {
    const url = await page.evaluate((id) => document.getElementById(id).toDataURL('image/png'), canvasId);
    fs.writeFileSync(`${outDir}/${name}.png`, Buffer.from(url.split(',')[1], 'base64'));
  }
  if (fps && r.title === 'ibvr: ready') {
    // Let the background fetches finish, then time frames back to back.
    await page.waitForFunction(() => window.ibvrViewer.fetchedBytes >= window.ibvrViewer.totalBytes, null,
      { timeout: 120000 }).catch(() => {});
    await page.evaluate(() => window.ibvrViewer.drawFrames(5));
    r.msPerFrame = await page.evaluate(() => window.ibvrViewer.drawFrames(30));
  }
  results[name] = r;
  await page.close();
}
await run('ranges', rangePort, query);
await run('no_ranges', noRangePort, query);
await run('truncated', rangePort, query.replace(/asset=[^&]*/, 'asset=truncated.olf'), { pixels: false });
await run('damaged', rangePort, query.replace(/asset=[^&]*/, 'asset=damaged.olf'));
await run('missing', rangePort, query.replace(/asset=[^&]*/, 'asset=no-such-file.olf'), { pixels: false });
await run('embed', rangePort, query, { html: 'embed.html', canvasId: 'app-canvas' });
await run('cubic', rangePort, query + '&filter=cubic');
await run('bad_filter', rangePort, query + '&filter=nearest', { pixels: false });
await run('views3', rangePort, query4 + '&views-per-vertex=3');
await run('views_default', rangePort, query4);
await run('minified', rangePort, queryFar);
await run('fitted', rangePort, queryFitted);
await run('bad_views', rangePort, query + '&views-per-vertex=5', { pixels: false });
if (fpsQuery) await run('fps', rangePort, fpsQuery, { pixels: false, fps: true });
await browser.close();
fs.writeFileSync(`${outDir}/results.json`, JSON.stringify(results, null, 2));
