// The review at the product's scale: Debian's chromium (playwright-core) against `pipeslam serve`
// over the kunming fixture (a real run without LiDAR and a synthetic 3.7 km map, meshed by the
// run's own mesher and tiled by `pipeslam render`: long_review_fixture.cpp). Checks what an
// operator needs of a 4 km review: the tables, an error plot with data, the slider to the
// route's end (and the interior there), pipe pixels in the 3D view at the network's scale and
// after going to a chainage (fine tiles streamed near it), a reload that keeps the page, and
// the inspection report printed by chromium.
//   node ui_long_test.mjs PIPESLAM_BINARY RUNS_DIR RUN_ID ARTIFACTS_DIR
import {execFileSync} from 'node:child_process';
import {mkdirSync, readFileSync, readdirSync} from 'node:fs';
import {join} from 'node:path';
import {check, launchChromium, playwrightChromium, startServer} from './harness.mjs';

const [binary, runs, runId, artifacts] = process.argv.slice(2);
if (!artifacts) throw new Error('usage: node ui_long_test.mjs PIPESLAM_BINARY RUNS_DIR RUN_ID ARTIFACTS_DIR');
const chromium = playwrightChromium();
mkdirSync(artifacts, {recursive: true});

const {server, url} = await startServer(binary, ['--runs', runs]);
const browser = await launchChromium(chromium);

// Pixels of the 3D view that are neither its background nor the trajectory's red line.
const pipePixels = () => {
  const src = document.querySelector('#review-3d canvas');
  const c = document.createElement('canvas');
  c.width = src.width;
  c.height = src.height;
  const g = c.getContext('2d');
  g.drawImage(src, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let n = 0;
  for (let i = 0; i < d.length; i += 4) {
    const [r, gr, b] = [d[i], d[i + 1], d[i + 2]];
    const background = Math.abs(r - 0x0e) + Math.abs(gr - 0x10) + Math.abs(b - 0x16) < 24;
    const trajectory = r > 200 && gr < 140 && b < 140;
    if (!background && !trajectory) ++n;
  }
  return n;
};

let failed = false;
try {
  const page = await browser.newPage({viewport: {width: 1400, height: 1000}});
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  page.setDefaultTimeout(120000);
  await page.goto(`${url}#/review/${encodeURIComponent(runId)}`);
  await page.waitForFunction(() => window.pipeslam.review && document.querySelector('#review-ape').textContent.includes('cooperative Leader'));
  check(true, 'the kunming review opens from its address with the APE table');
  const length = await page.evaluate(() => window.pipeslam.review.route_length_m);
  const max = await page.evaluate(() => Number(document.querySelector('#review-chainage').max));
  check(length > 3000 && max === Math.floor(length), `the chainage slider spans the ${length.toFixed(0)} m route (${max} m)`);

  await page.waitForFunction(() => window.pipeslam.apeSeries && window.pipeslam.apeSeries.length > 0);
  const plot = await page.evaluate(() => {
    const leader = window.pipeslam.apeSeries.find(s => s.name === 'cooperative Leader');
    const c = document.querySelector('#review-ape-plot');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let red = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] > 200 && d[i + 1] < 120 && d[i + 2] < 120) ++red;
    return {points: leader ? leader.error_m.length : 0, last: leader ? leader.chainage_m[leader.chainage_m.length - 1] : 0, red};
  });
  check(plot.points > 500 && plot.red > 200 && plot.last > 0.95 * length,
        `the error plot has the Leader's data to the route's end (${plot.points} points to ${plot.last.toFixed(0)} m, ${plot.red} red pixels)`);

  // The 3D view at the network's scale: the coarse level, drawn as a line of pipe pixels.
  await page.waitForFunction(() => window.pipeslam.map3d && window.pipeslam.map3d.loadedTiles > 0 && window.pipeslam.map3d.path.length > 1);
  await page.locator('#review-3d').scrollIntoViewIfNeeded();
  await page.waitForTimeout(1500);
  const far = await page.evaluate(pipePixels);
  const tiles = await page.evaluate(() => window.pipeslam.map3d.children.length);
  await page.locator('#review-3d').screenshot({path: join(artifacts, 'long-3d-network.png'), timeout: 120000});
  check(far > 800, `the 3D view shows the pipe at the network's scale (${far} pipe pixels; ${tiles} fine tiles not loaded)`);

  // The slider to the route's end: the camera goes there, fine tiles stream in around it, and
  // the interior is rendered there.
  const end = Math.floor(length) - 20;
  await page.evaluate((s) => {
    const slider = document.querySelector('#review-chainage');
    slider.value = String(s);
    slider.dispatchEvent(new Event('change'));
  }, end);
  await page.waitForFunction(() => window.pipeslam.map3d.fine.size > 0);
  await page.waitForTimeout(1500);
  const near = await page.evaluate(pipePixels);
  const fine = await page.evaluate(() => window.pipeslam.map3d.fine.size);
  await page.locator('#review-3d').screenshot({path: join(artifacts, 'long-3d-near-end.png'), timeout: 120000});
  check(fine > 0 && fine <= 40 && near > 20000,
        `at ${end} m the 3D view streams ${fine} of ${tiles} fine tiles and shows the pipe (${near} pipe pixels)`);
  await page.waitForFunction((s) => {
    const img = document.querySelector('#review-interior');
    return img.naturalWidth > 0 && img.src.includes(`chainage=${s}`);
  }, end);
  check(true, `the interior at ${end} m (near the route's end) is rendered`);
  await page.locator('#review-interior').screenshot({path: join(artifacts, 'long-interior-end.png'), timeout: 120000});

  // A reload keeps the review.
  await page.reload();
  await page.waitForFunction((id) => document.querySelector('#page-review').classList.contains('active') &&
                                     window.pipeslam.review && window.pipeslam.review.id === id, runId);
  check(true, 'a reload keeps the kunming review');

  // The inspection report prints (chromium's --print-to-pdf, read back with poppler).
  const reportHref = await page.evaluate(() => document.querySelector('#review-report').href);
  const pdf = join(artifacts, 'long-inspection-report.pdf');
  execFileSync(process.env.CHROMIUM || '/usr/bin/chromium',
               ['--headless', '--no-sandbox', '--disable-gpu', '--no-pdf-header-footer', `--print-to-pdf=${pdf}`, reportHref],
               {stdio: 'ignore', timeout: 300000});
  const pages = Number(/Pages:\s+(\d+)/.exec(execFileSync('pdfinfo', [pdf]).toString())[1]);
  const text = execFileSync('pdftotext', ['-layout', pdf, '-']).toString();
  execFileSync('pdftoppm', ['-r', '50', '-f', '1', '-l', '1', pdf, join(artifacts, 'long-report-page')]);
  const ppmName = readdirSync(artifacts).find(f => f.startsWith('long-report-page') && f.endsWith('.ppm'));
  const ppm = readFileSync(join(artifacts, ppmName));
  const header = /^P6\s+(\d+)\s+(\d+)\s+255\s/.exec(ppm.toString('latin1', 0, 40));
  const [w, h] = [Number(header[1]), Number(header[2])];
  const pixels = ppm.subarray(header[0].length);
  let route = 0;
  for (let i = 0; i < w * h; ++i) {
    const [r, g, b] = [pixels[3 * i], pixels[3 * i + 1], pixels[3 * i + 2]];
    if (b > 150 && b - r > 80 && g < 140) ++route;
  }
  check(pages >= 2 && /Inspection report/.test(text) && /kunming/.test(text) && route > 50,
        `the kunming report prints: ${pages} pages, the route drawn on page 1 (${route} route-blue pixels)`);
  // Compare: the parameters and headline figures side by side with B's difference from A (one
  // run here, so A and B are the same run and every difference is nought).
  await page.goto(`${url}#/compare`);
  await page.waitForFunction(() => document.querySelector('#compare-diff table') &&
                                   document.querySelectorAll('#compare-body > div').length === 2);
  const diff = await page.evaluate(() => [...document.querySelectorAll('#compare-diff tr')].map(tr => [...tr.cells].map(c => c.textContent)));
  const leader = diff.find(r => r[0] === 'cooperative Leader APE rmse (m)');
  check(diff.some(r => r[0] === 'noise preset' && r[1] === 'datasheet') && leader && leader[1] === leader[2] &&
        /^\+0\.0000 \(1\.00x\)$/.test(leader[3]),
        `compare tabulates both runs' parameters and figures with the difference (${leader && leader.join(' | ')})`);
  check(errors.length === 0, 'no script errors on the page' + (errors.length ? ': ' + errors.join('; ') : ''));
} catch (e) {
  failed = true;
  console.error(e);
} finally {
  await browser.close();
  server.kill('SIGTERM');
}
process.exit(failed ? 1 : 0);
