// Benchmark: how soon a run's review is usable in Debian's chromium over loopback, and what it
// fetched by then. "Usable": the APE table, the 3D view's first level drawn, and the interior
// picture at the slider's chainage shown; the error plot's data is timed beside them. Two page
// loads: cold (the server's first look at the run) and warm (the same server again).
//   [SETTLE=S] [VERBOSE=1] [SCREENSHOT=FILE.png] node review_bench.mjs PIPESLAM_BINARY RUNS_DIR RUN_ID
// SCREENSHOT: the warm load's whole page, once everything above is shown.
import {launchChromium, playwrightChromium, startServer} from './harness.mjs';

const [binary, runs, runId] = process.argv.slice(2);
if (!runId) throw new Error('usage: node review_bench.mjs PIPESLAM_BINARY RUNS_DIR RUN_ID');
const chromium = playwrightChromium();
const {server, url} = await startServer(binary, ['--runs', runs]);
const browser = await launchChromium(chromium);
const results = [];
try {
  // SETTLE=S: the first visit S seconds after the server started (it reads the newest finished
  // run's review scene at start), as an operator opening the address it printed; by default at once.
  const settle = Number(process.env.SETTLE || 0);
  if (settle > 0) await new Promise((r) => setTimeout(r, 1000 * settle));
  for (const label of [settle > 0 ? `first visit after ${settle} s` : 'cold', 'warm']) {
    const context = await browser.newContext({viewport: {width: 1400, height: 1000}});
    const page = await context.newPage();
    let bytes = 0, requests = 0;
    const t0 = Date.now();
    page.on('requestfinished', async (r) => {
      try {
        const s = await r.sizes();
        bytes += s.responseBodySize + s.responseHeadersSize;
        ++requests;
        if (process.env.VERBOSE) console.log(label, ((Date.now() - t0) / 1000).toFixed(2), r.url().replace(url, '/').slice(0, 90), s.responseBodySize);
      } catch (e) { /* the page moved on */ }
    });
    const at = {};
    const when = (name, fn) => page.waitForFunction(fn, null, {timeout: 300000}).then(() => {
      at[name] = (Date.now() - t0) / 1000;
      if (name === 'view') at.bytes_at_view = bytes, at.requests_at_view = requests;
    });
    await page.goto(`${url}#/review/${encodeURIComponent(runId)}`);
    await Promise.all([
      when('tables', () => window.pipeslam.review && document.querySelector('#review-ape').textContent.includes('cooperative Leader')),
      when('3d', () => window.pipeslam.map3d && window.pipeslam.map3d.loadedTiles > 0),
      when('interior', () => document.querySelector('#review-interior').naturalWidth > 0),
      when('plot', () => window.pipeslam.apeSeries && window.pipeslam.apeSeries.length > 0),
    ]);
    at.view = Math.max(at.tables, at['3d'], at.interior);
    at.bytes_at_view = bytes;
    results.push({label, ...at, bytes_mb: +(bytes / 1e6).toFixed(1), requests});
    if (label === 'warm' && process.env.SCREENSHOT) await page.screenshot({path: process.env.SCREENSHOT, fullPage: true});
    await context.close();
  }
} finally {
  await browser.close();
  server.kill('SIGTERM');
}
for (const r of results) {
  console.log(`${r.label}: tables ${r.tables.toFixed(2)} s, 3D first level ${r['3d'].toFixed(2)} s, interior ` +
              `${r.interior.toFixed(2)} s, error plot ${r.plot.toFixed(2)} s; usable at ${r.view.toFixed(2)} s; ` +
              `${r.bytes_mb} MB in ${r.requests} responses by the last of these`);
}
