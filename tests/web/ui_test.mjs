// Browser test of the operator UI: Debian's chromium driven by playwright-core (never a
// downloaded browser), against a real `pipeslam serve` on a free port with an empty runs
// folder. Plans and starts a run in the room, watches the live stream advance, opens the
// review, loads mesh tiles in the 3D view (WebGL through SwiftShader), adds an annotation,
// reloads and finds it kept. Screenshots go to the artefacts folder.
//   node ui_test.mjs PIPESLAM_BINARY ARTIFACTS_DIR
import {execFileSync, spawn} from 'node:child_process';
import {mkdirSync, mkdtempSync, readFileSync, readdirSync, rmSync, writeFileSync} from 'node:fs';
import {tmpdir} from 'node:os';
import {join} from 'node:path';
import {check, launchChromium, playwrightChromium, startServer} from './harness.mjs';

const [binary, artifacts] = process.argv.slice(2);
if (!binary || !artifacts) throw new Error('usage: node ui_test.mjs PIPESLAM_BINARY ARTIFACTS_DIR');
const chromium = playwrightChromium();
mkdirSync(artifacts, {recursive: true});
const runs = mkdtempSync(join(tmpdir(), 'pipeslam-ui-test-'));
const worlds = mkdtempSync(join(tmpdir(), 'pipeslam-ui-worlds-'));

// A binary STL of a straight pipe's inner wall, open at both ends: 0.5 m bore, 6 m along x,
// normals facing the bore.
function straightPipeStl(path) {
  const around = 32, rings = 13, r = 0.25, length = 6;
  const at = (i, k) => [length * i / (rings - 1), r * Math.cos(2 * Math.PI * k / around), r * Math.sin(2 * Math.PI * k / around)];
  const triangles = [];
  for (let i = 0; i + 1 < rings; ++i) {
    for (let k = 0; k < around; ++k) {
      const a = at(i, k), b = at(i, k + 1), c = at(i + 1, k), d = at(i + 1, k + 1);
      triangles.push([a, c, b], [b, c, d]);
    }
  }
  const buf = Buffer.alloc(84 + 50 * triangles.length);
  buf.writeUInt32LE(triangles.length, 80);
  triangles.forEach((t, n) => t.forEach((v, j) => v.forEach((x, q) => buf.writeFloatLE(x, 84 + 50 * n + 12 + 12 * j + 4 * q))));
  writeFileSync(path, buf);
}
const stl = join(worlds, 'upload-straight.stl');
straightPipeStl(stl);
const junk = join(worlds, 'junk.stl');
writeFileSync(junk, Buffer.from('this is not a mesh, only words, but long enough to pass for a header of some kind......'));

const {server, url} = await startServer(binary, ['--runs', runs, '--worlds', join(worlds, 'imported')]);
const browser = await launchChromium(chromium);
let failed = false;
try {
  const page = await browser.newPage({viewport: {width: 1400, height: 1000}});
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));

  // Plan.
  await page.goto(url);
  await page.waitForFunction(() => document.querySelector('#plan-summary').textContent.includes('route'));
  check(await page.locator('#plan-world option').count() >= 3, 'the built-in worlds are offered');
  await page.selectOption('#plan-world', 'simple-pipe');
  await page.waitForFunction(() => document.querySelector('#plan-entry').options.length >= 2);
  await page.waitForFunction(() => /route planned: [0-9.]+ m/.test(document.querySelector('#plan-summary').textContent));
  check(true, 'simple-pipe: a route between two openings is planned and its length shown');
  await page.screenshot({path: join(artifacts, '1-plan.png')});

  // Import a CAD model as a world: a broken one is refused with the reason, a good one is
  // listed, selected and planned.
  await page.setInputFiles('#import-file', junk);
  await page.fill('#import-name', 'junk');
  await page.click('#import-start');
  await page.waitForFunction(() => document.querySelector('#import-error').textContent.length > 0);
  const refusal = await page.textContent('#import-error');
  check(/junk\.stl: .*(truncated|not an STL)/.test(refusal), `a broken model is refused with the reason (${refusal})`);
  await page.setInputFiles('#import-file', stl);
  await page.fill('#import-name', 'straight-cad');
  await page.click('#import-start');
  await page.waitForFunction(() => /straight-cad: .* 2 openings/.test(document.querySelector('#import-summary').textContent),
                             null, {timeout: 60000});
  const imported = await page.textContent('#import-summary');
  check(/centreline 6\.0\d m/.test(imported) && /round 500 mm/.test(imported), `the import summary (${imported})`);
  await page.waitForFunction(() => document.querySelector('#plan-world').value === 'straight-cad');
  await page.waitForFunction(() => /route planned: 6\.[0-9]+ m/.test(document.querySelector('#plan-summary').textContent));
  check(true, 'the imported world is listed, selected and a route through it planned');
  await page.screenshot({path: join(artifacts, '1b-import.png')});
  await page.selectOption('#plan-world', 'room');
  await page.waitForFunction(() => document.querySelector('#plan-entry').disabled);
  // A refused plan: the message in the request's words, and no stale summary above it.
  const defaults = await page.evaluate(() => ({dmin: document.querySelector('#plan-form input[name=d_min_m]').value,
                                               dmax: document.querySelector('#plan-form input[name=d_max_m]').value}));
  await page.fill('#plan-form input[name=d_min_m]', '2');
  await page.fill('#plan-form input[name=d_max_m]', '2.1');
  await page.dispatchEvent('#plan-form input[name=d_max_m]', 'change');
  await page.waitForFunction(() => document.querySelector('#plan-error').textContent.includes('d_max_m'));
  const refused = await page.evaluate(() => ({error: document.querySelector('#plan-error').textContent,
                                              summary: document.querySelector('#plan-summary').textContent}));
  check(/d_max_m: 2\.1 m must exceed d_min_m \(2 m\) by at least 0\.2 m/.test(refused.error) && !/plan:\d/.test(refused.error) &&
        !/expected mission/.test(refused.summary),
        `a refused plan names the request's fields and drops the old summary (${refused.error} | ${refused.summary})`);
  await page.fill('#plan-form input[name=d_min_m]', defaults.dmin);
  await page.fill('#plan-form input[name=d_max_m]', defaults.dmax);
  await page.dispatchEvent('#plan-form input[name=d_max_m]', 'change');
  await page.fill('#plan-form input[name=seed]', '3');
  await page.dispatchEvent('#plan-form input[name=seed]', 'change');
  await page.waitForFunction(() => /expected mission/.test(document.querySelector('#plan-summary').textContent));

  // Start and watch.
  await page.click('#plan-start');
  await page.waitForFunction(() => document.querySelector('#page-live').classList.contains('active'));
  await page.waitForFunction(() => window.pipeslam.liveEvents >= 5 && document.querySelector('#live-progress').value > 0,
                             null, {timeout: 120000});
  // Record the whole run's progress and its ETA text as they change.
  await page.evaluate(() => {
    window.__overall = [];
    window.__eta = new Set();
    setInterval(() => {
      window.__overall.push(document.querySelector('#live-overall').value);
      window.__eta.add(document.querySelector('#live-eta').textContent);
    }, 100);
  });
  const firstProgress = await page.evaluate(() => document.querySelector('#live-progress').value);
  await page.waitForFunction((v) => document.querySelector('#live-progress').value > v, firstProgress, {timeout: 120000});
  check(true, 'the live stream advances (progress, stage, errors)');
  // The two robots on one pixel (as on a 4 km network) and at the canvas' far corner: their
  // labels must still neither overlap nor leave it (they were drawn on top of each other, cut).
  const labels = await page.evaluate(() => {
    const c = window.pipeslam.liveCanvas;
    const saved = c.robots;
    const corner = c.robots.leader && c.robots.leader.estimate ? c.robots.leader.estimate : [0, 0, 0];
    let far = corner;
    for (const n of (c.network && c.network.nodes) || []) far = n.at;
    c.setRobots({leader: {estimate: far, truth: far}, follower: {estimate: far, truth: far}});
    const out = {boxes: c.labels.map(b => [...b]), w: c.canvas.width, h: c.canvas.height};
    c.setRobots(saved);
    return out;
  });
  const overlap = (a, b) => !(a[0] + a[2] < b[0] || b[0] + b[2] < a[0] || a[1] < b[1] - 12 || b[1] < a[1] - 12);
  const clear = labels.boxes.every((a, i) => labels.boxes.every((b, j) => i === j || !overlap(a, b))) &&
                labels.boxes.every(([x, y, w]) => x >= 0 && x + w <= labels.w && y - 12 >= 0 && y <= labels.h);
  check(labels.boxes.length >= 2 && clear,
        `the live map's labels (the robots and any openings: ${labels.boxes.length}) neither overlap nor leave the canvas`);
  await page.waitForFunction(() => document.querySelector('#live-frame').getAttribute('src'), null, {timeout: 120000});
  check(true, 'a live map frame arrives');
  await page.screenshot({path: join(artifacts, '2-live.png')});
  await page.waitForFunction(() => document.querySelector('#live-status').textContent.startsWith('finished'),
                             null, {timeout: 300000});
  check(true, 'the run finishes');
  await page.waitForTimeout(300);
  const whole = await page.evaluate(() => ({values: window.__overall, eta: [...window.__eta]}));
  const monotone = whole.values.every((v, i) => i === 0 || v >= whole.values[i - 1]);
  const spread = new Set(whole.values.map(v => Math.round(v * 20))).size;
  check(monotone && whole.values[whole.values.length - 1] === 1 && spread >= 5 &&
        whole.eta.some(t => / left$/.test(t)),
        `the whole run's progress only advances, through the phases, to 100 %, with an ETA (${spread} steps of 5 %; ${whole.eta.slice(0, 3).join(' | ')})`);
  const ended = await page.evaluate(() => ({cancel: document.querySelector('#live-cancel').disabled,
                                            phase: document.querySelector('#live-phase').textContent}));
  check(ended.cancel && ended.phase === 'finished',
        'a finished run offers no Cancel and names no running phase' + (ended.cancel ? '' : ': Cancel enabled') +
        (ended.phase === 'finished' ? '' : `: phase '${ended.phase}'`));

  // Review.
  await page.click('#live-review');
  await page.waitForFunction(() => document.querySelector('#review-ape').textContent.includes('cooperative Leader'));
  check(true, 'the APE table lists the cooperative Leader beside the paper');
  // The UI checked the run's report against the schema the server serves; the test checks it
  // again with the same checker, so a report that does not fit fails here by name.
  const fit = await page.evaluate(async () => {
    const {checkAgainstSchema} = await import('/report_schema.js');
    const schema = await (await fetch('/report.schema.json')).json();
    const run = await (await fetch(location.pathname.replace(/[^/]*$/, '') + 'api/runs/' +
                                   encodeURIComponent(document.querySelector('#review-run').textContent.split(' ')[0]))).json();
    return {problems: checkAgainstSchema(schema, run.report), notice: !document.querySelector('#review-schema').hidden,
            followerOnline: document.querySelector('#review-ape').textContent.includes('cooperative Follower, online')};
  });
  check(fit.problems.length === 0 && !fit.notice,
        `the run's report fits report.schema.json (served) and the review shows no notice` +
        (fit.problems.length ? `: ${fit.problems.slice(0, 3).join('; ')}` : '') + (fit.notice ? ': notice shown' : ''));
  check(fit.followerOnline, "the APE table has every method the schema declares (the Follower's online row too)");
  const verdict = await page.textContent('#review-verdict');
  check(/Quality verdict: (PASS \(\d+ checks\)|FAIL \(\d+ of \d+ checks failed\))/.test(verdict) &&
        verdict.includes('cooperative Leader APE rmse'), `the review shows the run's quality verdict (${verdict.slice(0, 60)})`);
  const mapText = await page.evaluate(() => document.querySelector('#review-map').textContent);
  const mapShown = /information along the axis on straights \d/.test(mapText) &&
                   /mapping time\s*[\d.]+ s of the run's [\d.]+ s/.test(mapText);
  check(mapShown, 'the map table shows the ICP peer\'s degeneracy along the axis and the mapping share' +
                  (mapShown ? '' : ': ' + mapText));
  check(/cooperative, local \(\d+ of \d+ 10 m tiles aligned\)/.test(mapText),
        'the map table gives the local quality (tiles aligned to the truth) beside the global');
  // The worst tiles of the local figures, each a link to its chainage.
  const worst = await page.evaluate(() => {
    const link = document.querySelector('#review-map a.tile-link');
    if (!link) return {links: 0};
    link.click();
    return {links: document.querySelectorAll('#review-map a.tile-link').length, target: Number(link.dataset.chainage),
            slider: Number(document.querySelector('#review-chainage').value)};
  });
  check(worst.links > 0 && Math.abs(worst.slider - worst.target) <= 1,
        `the map table links the local map's worst tiles to their chainage (${worst.links} links; slider at ${worst.slider} for ${worst.target})`);
  const slider = await page.evaluate(() => ({max: Number(document.querySelector('#review-chainage').max),
                                             length: window.pipeslam.review.route_length_m}));
  check(slider.length > 0 && slider.max === Math.floor(slider.length),
        `the chainage slider spans the route (${slider.max} of ${slider.length} m)`);
  await page.waitForFunction(() => window.pipeslam.map3d && window.pipeslam.map3d.loadedTiles > 0, null, {timeout: 120000});
  check(true, 'mesh tiles load in the 3D view (GLTFLoader, WebGL)');
  // The 3D camera: wheel zoom to the cursor, go to the slider's chainage, reset; a scale bar.
  await page.waitForFunction(() => window.pipeslam.map3d.path.length > 1, null, {timeout: 30000});
  const camera = await page.evaluate(async () => {
    const m = window.pipeslam.map3d;
    const home = m.controls.target.clone();
    document.querySelector('#review-chainage').value = '10';
    document.querySelector('#review-chainage').dispatchEvent(new Event('change'));
    const moved = m.controls.target.clone();
    const p = m.path.find(q => q.s >= 10) || m.path[m.path.length - 1];
    const onPath = moved.distanceTo(m.toScene(p.p));
    document.querySelector('#review-3d-reset').click();
    return {zoomToCursor: m.controls.zoomToCursor, moved: moved.distanceTo(home), onPath,
            back: m.controls.target.distanceTo(home), scale: document.querySelector('#review-3d .scale-bar').textContent};
  });
  check(camera.zoomToCursor && camera.moved > 1 && camera.onPath < 3.5 && camera.back < 1e-6 && /^\d+(\.\d+)? (cm|m|km)$/.test(camera.scale),
        `the 3D camera goes to the chainage and back, zooms to the cursor, with a scale bar (${JSON.stringify(camera)})`);
  // A click in the 3D view (not a drag) on the trajectory moves the review there.
  await page.locator('#review-3d canvas').scrollIntoViewIfNeeded();
  const aim = await page.evaluate(() => {
    const m = window.pipeslam.map3d;
    const q = m.path[Math.floor(m.path.length * 0.7)];
    return {s: q.s, p: q.p, at: m.screenOf(q.s)};
  });
  check(aim.at !== null, `the trajectory's point at ${aim.s.toFixed(1)} m is on screen in the reset view`);
  const box3d = await page.locator('#review-3d canvas').boundingBox();
  await page.mouse.click(box3d.x + aim.at[0], box3d.y + aim.at[1]);
  await page.waitForFunction((p) => {
    const m = window.pipeslam.map3d;
    const s = Number(document.querySelector('#review-chainage').value);
    const q = m.path.find(x => x.s >= s) || m.path[m.path.length - 1];
    return Math.hypot(q.p[0] - p[0], q.p[1] - p[1], q.p[2] - p[2]) < 1.0 && m.here.visible;
  }, aim.p, {timeout: 10000});
  check(true, `a click on the trajectory in 3D moves the review to its chainage (${await page.inputValue('#review-chainage')} m, aimed at ${aim.s.toFixed(1)} m)`);
  await page.click('#review-3d-reset');
  await page.waitForFunction(() => document.querySelector('#review-interior').naturalWidth > 0, null, {timeout: 60000});
  check(true, 'the interior view at the chainage is rendered by the server');
  await page.waitForFunction(() => document.querySelector('#review-unrolled').hidden &&
                                   /none for this run/.test(document.querySelector('#review-unrolled-note').textContent),
                             null, {timeout: 60000});
  check(true, 'a room has no unrolled wall: the review says so instead of a broken picture');
  await page.screenshot({path: join(artifacts, '3-review.png'), fullPage: true});
  await page.setViewportSize({width: 800, height: 900});
  await page.waitForTimeout(300);
  const widths = await page.evaluate(() => ({scroll: document.documentElement.scrollWidth, client: document.documentElement.clientWidth}));
  check(widths.scroll <= widths.client, `at 800 px the review does not scroll sideways (${widths.scroll} of ${widths.client} px)`);
  await page.screenshot({path: join(artifacts, '3b-review-800px.png')});
  await page.setViewportSize({width: 1400, height: 1000});

  // The error plot: data from the server, the Leader's curve drawn, hover tells a point's
  // figures, a click moves the review's chainage there.
  // The viewport was just 800 px wide and is wide again: the plot must have been redrawn at its
  // present width (its ResizeObserver), or the points read here are the narrow layout's.
  await page.waitForFunction(() => {
    const c = document.querySelector('#review-ape-plot');
    return window.pipeslam.apeSeries && window.pipeslam.apeSeries.length > 0 &&
           c.width === Math.round(c.clientWidth * (window.devicePixelRatio || 1));
  }, null, {timeout: 30000});
  const plot = await page.evaluate(() => {
    const leader = window.pipeslam.apeSeries.find(s => s.name === 'cooperative Leader');
    const c = document.querySelector('#review-ape-plot');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let red = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] > 200 && d[i + 1] < 120 && d[i + 2] < 120) ++red;
    // A Leader point that no other series' point lies within 8 px of, nearest the middle: on a
    // small run the curves overlap, and the hover then rightly names whichever point is closest.
    const all = window.pipeslam.apePlot.points;
    const others = all.filter(p => p[2] !== leader);
    const own = all.filter(p => p[2] === leader);
    const isolated = own.filter(p => others.every(q => (q[0] - p[0]) ** 2 + (q[1] - p[1]) ** 2 > 64));
    const pool = isolated.length > 0 ? isolated : own;
    const mid = pool[Math.floor(pool.length / 2)];
    return {points: leader ? leader.error_m.length : 0, red, at: mid ? [mid[0], mid[1]] : null,
            chainage: mid ? leader.chainage_m[mid[3]] : null};
  });
  check(plot.points > 10 && plot.red > 100, `the error plot has the Leader's data (${plot.points} points, ${plot.red} red pixels)`);
  await page.locator('#review-ape-plot').scrollIntoViewIfNeeded();
  const plotBox = await page.locator('#review-ape-plot').boundingBox();
  await page.mouse.move(plotBox.x + plot.at[0], plotBox.y + plot.at[1]);
  await page.waitForFunction(() => !document.querySelector('#review-ape-tip').hidden);
  const tip = await page.evaluate(() => document.querySelector('#review-ape-tip').textContent);
  check(/^cooperative Leader: [\d.]+ m at [\d.]+ m chainage, t [\d.]+ s$/.test(tip), `hovering the plot tells the point (${tip})`);
  await page.mouse.click(plotBox.x + plot.at[0], plotBox.y + plot.at[1]);
  await page.waitForFunction((s) => Math.abs(Number(document.querySelector('#review-chainage').value) - s) <= 0.5, plot.chainage);
  check(true, `a click on the plot moves the review to ${plot.chainage.toFixed(1)} m`);

  // Annotate, reload, find it kept.
  const runId = await page.evaluate(() => window.pipeslam.review.id);
  await page.fill('#annotation-form input[name=chainage_m]', '7.5');
  await page.fill('#annotation-form input[name=note]', 'deposit on the invert');
  await page.click('#annotation-form button[type=submit]');
  await page.waitForFunction(() => document.querySelector('#annotation-list').textContent.includes('deposit on the invert'));
  await page.goto(`${url}?run=${encodeURIComponent(runId)}`);
  await page.waitForFunction(() => document.querySelector('#annotation-list').textContent.includes('7.5 m: deposit on the invert'),
                             null, {timeout: 30000});
  check(true, 'the annotation is kept across a reload');
  // The address follows the page: a reload of #/review/ID opens that review, Back returns to it.
  await page.goto(`${url}#/review/${encodeURIComponent(runId)}`);
  await page.reload();
  await page.waitForFunction((id) => document.querySelector('#page-review').classList.contains('active') &&
                                     window.pipeslam.review && window.pipeslam.review.id === id, runId, {timeout: 30000});
  check(true, 'a reload of #/review/ID opens that review');
  await page.click('nav button[data-page=plan]');
  await page.waitForFunction(() => location.hash === '#/plan');
  await page.goBack();
  await page.waitForFunction(() => document.querySelector('#page-review').classList.contains('active') &&
                                   location.hash.startsWith('#/review/'), null, {timeout: 10000});
  check(true, 'Back from Plan returns to the review, not out of the app');
  await page.screenshot({path: join(artifacts, '4-annotation-kept.png'), fullPage: true});

  // The inspection report prints: chromium's own --print-to-pdf on the review's link, the PDF
  // read back with poppler (pdftotext, pdftoppm): its text, and the route drawn on page 1.
  const reportHref = await page.evaluate(() => document.querySelector('#review-report').href);
  check(reportHref.endsWith(`/api/runs/${encodeURIComponent(runId)}/report`), `the review links the inspection report (${reportHref})`);
  const pdf = join(artifacts, 'inspection-report.pdf');
  execFileSync(process.env.CHROMIUM || '/usr/bin/chromium',
               ['--headless', '--no-sandbox', '--disable-gpu', '--no-pdf-header-footer', `--print-to-pdf=${pdf}`, reportHref],
               {stdio: 'ignore', timeout: 120000});
  const pages = Number(/Pages:\s+(\d+)/.exec(execFileSync('pdfinfo', [pdf]).toString())[1]);
  const text = execFileSync('pdftotext', ['-layout', pdf, '-']).toString();
  check(pages >= 2 && /Inspection report/.test(text) && /Quality verdict: (PASS|FAIL)/.test(text) &&
        /7\.50\s+.*deposit on the invert/.test(text) && /cooperative Leader/.test(text),
        `the report prints: ${pages} pages with the header, the verdict, the APE table and the observation`);
  execFileSync('pdftoppm', ['-r', '50', '-f', '1', '-l', '1', pdf, join(artifacts, 'inspection-report-page')]);
  const ppmName = readdirSync(artifacts).find(f => f.startsWith('inspection-report-page') && f.endsWith('.ppm'));
  const ppm = readFileSync(join(artifacts, ppmName));
  const header = /^P6\s+(\d+)\s+(\d+)\s+255\s/.exec(ppm.toString('latin1', 0, 40));
  const [w, h] = [Number(header[1]), Number(header[2])];
  const pixels = ppm.subarray(header[0].length);
  let ink = 0, route = 0;
  for (let i = 0; i < w * h; ++i) {
    const [r, g, b] = [pixels[3 * i], pixels[3 * i + 1], pixels[3 * i + 2]];
    if (r + g + b < 384) ++ink;
    if (b > 150 && b - r > 80 && g < 140) ++route;  // the route's blue (#1f5fbf)
  }
  check(ink > 0.005 * w * h && route > 50, `page 1 has text and the route drawn (${ink} dark, ${route} route-blue pixels of ${w}x${h})`);
  check(errors.length === 0, 'no script errors on the page' + (errors.length ? ': ' + errors.join('; ') : ''));

  // A second server with a token (from the environment): the UI loads from one ?token= visit
  // (its scripts come with the cookie that visit left), and the address it prints masks the token.
  const token = 'ui-test-token-' + process.pid;
  const guarded = spawn(binary, ['serve', '--port', '0', '--runs', join(runs, 'guarded'), '--worlds', join(worlds, 'imported')],
                        {stdio: ['ignore', 'pipe', 'inherit'], env: {...process.env, PIPESLAM_TOKEN: token}});
  try {
    const printed = await new Promise((resolve, reject) => {
      let out = '';
      const timer = setTimeout(() => reject(new Error('token server did not start: ' + out)), 20000);
      guarded.stdout.on('data', (d) => {
        out += d;
        const m = out.match(/http:\/\/127\.0\.0\.1:(\d+)\/\S*/);
        if (m) { clearTimeout(timer); resolve(m[0]); }
      });
    });
    check(!printed.includes(token), `the token is printed masked (${printed})`);
    const guardedUrl = printed.replace(/\?.*$/, '');
    const tokenPage = await browser.newPage({viewport: {width: 1200, height: 800}});
    const tokenErrors = [];
    tokenPage.on('pageerror', (e) => tokenErrors.push(e.message));
    await tokenPage.goto(`${guardedUrl}?token=${token}`);
    await tokenPage.waitForFunction(() => document.querySelectorAll('#plan-world option').length >= 3, null, {timeout: 30000});
    check(tokenErrors.length === 0, 'with --token the UI loads and lists the worlds' + (tokenErrors.length ? ': ' + tokenErrors.join('; ') : ''));

    // A page of another origin (the token server's) tries to start a run on the first server
    // the way a hostile site would: a no-cors POST with a text/plain body.
    const before = (await (await fetch(url + 'api/runs')).json()).length;
    await tokenPage.evaluate(async (target) => {
      try {
        await fetch(target + 'api/runs', {method: 'POST', mode: 'no-cors', body: JSON.stringify({world: 'room', seed: 9})});
      } catch (e) { /* an opaque failure is fine */ }
    }, url);
    await new Promise((r) => setTimeout(r, 500));
    const after = (await (await fetch(url + 'api/runs')).json()).length;
    check(after === before, `a cross-origin no-cors POST starts no run (${before} runs before, ${after} after)`);
    await tokenPage.close();
  } finally {
    guarded.kill('SIGTERM');
    await new Promise((r) => guarded.on('exit', r));
  }
} catch (e) {
  failed = true;
  console.error(e);
} finally {
  await browser.close();
  server.kill('SIGTERM');
  await new Promise((r) => server.on('exit', r));
  rmSync(runs, {recursive: true, force: true});
  rmSync(worlds, {recursive: true, force: true});
}
process.exit(failed ? 1 : 0);
