// pipeslam's operator UI: plan an inspection, watch it run, review and compare results.
import {api, events, fileUrl, parseTum, withToken, uploadWorld} from './api.js';
import {NetworkCanvas} from './network_canvas.js';
import {ApePlot} from './ape_plot.js';
import {checkAgainstSchema} from './report_schema.js';

const $ = (id) => document.getElementById(id);
const state = {runs: [], selected: null, world: null, source: null, map3d: null, liveEvents: 0};
window.pipeslam = state;  // for the browser tests and for curious operators

const fmt = (v, digits = 4) => (typeof v === 'number' ? v.toFixed(digits) : '-');
const duration = (s) => s >= 3600 ? `${(s / 3600).toFixed(1)} h` : s >= 60 ? `${(s / 60).toFixed(0)} min` : `${s.toFixed(0)} s`;

// The address follows the page (#/plan, #/live/ID, #/review/ID, #/compare), so that a reload
// stays where it was and Back goes to the previous page, not out of the app.
let routing = false;  // set while the address itself is being followed

function show(page, id) {
  for (const b of document.querySelectorAll('nav button')) b.classList.toggle('active', b.dataset.page === page);
  for (const p of document.querySelectorAll('.page')) p.classList.toggle('active', p.id === `page-${page}`);
  if (page === 'compare') fillCompare();
  const hash = `#/${page}` + (id ? `/${encodeURIComponent(id)}` : '');
  if (!routing && location.hash !== hash) history.pushState(null, '', hash);
}

async function follow() {
  const [, page, id] = (location.hash.match(/^#\/(plan|live|review|compare)(?:\/(.+))?$/) || []);
  // openReview and watch call show() before their first await: the flag covers just that.
  routing = true;
  let loading = null;
  try {
    if (page === 'review' && id) loading = openReview(decodeURIComponent(id));
    else if (page === 'live' && id) loading = watch(decodeURIComponent(id));
    else show(page || 'plan');
  } finally {
    routing = false;
  }
  if (loading) await loading;
}
window.addEventListener('popstate', follow);

// --- runs list ------------------------------------------------------------------------------

async function refreshRuns() {
  try {
    state.runs = await api('/api/runs');
    $('server-status').textContent = '';
  } catch (e) {
    $('server-status').textContent = 'server unreachable: ' + e.message;
    return;
  }
  const list = $('run-list');
  list.innerHTML = '';
  for (const r of state.runs) {
    const li = document.createElement('li');
    li.dataset.id = r.id;
    li.classList.toggle('selected', r.id === state.selected);
    const figure = r.figures && typeof r.figures.cooperative === 'number' ? ` · APE ${r.figures.cooperative.toFixed(3)} m` : '';
    li.innerHTML = `<b>${r.world}</b> seed ${r.seed} <span class="status-${r.status}">${r.status}</span>${figure}<br><small>${r.id}</small>`;
    li.onclick = () => {
      if (r.status === 'running' || r.status === 'queued') watch(r.id);
      else openReview(r.id);
    };
    list.appendChild(li);
  }
}

// --- plan -----------------------------------------------------------------------------------

const planCanvas = new NetworkCanvas($('plan-canvas'));

async function loadWorlds(pick) {
  const worlds = await api('/api/worlds');
  const select = $('plan-world');
  select.innerHTML = worlds.map(w => `<option value="${w.name}">${w.name}${w.imported ? ' (imported)' : ''}</option>`).join('');
  select.value = pick && worlds.some(w => w.name === pick) ? pick : worlds.some(w => w.name === 'room') ? 'room' : worlds[0].name;
  await selectWorld(select.value);
}

function importSummary(s) {
  const profiles = [...new Set(s.pipes.map(p => p.profile === 'round'
    ? `round ${(p.inner_diameter_m * 1000).toFixed(0)} mm`
    : `${p.width_m.toFixed(2)} x ${p.height_m.toFixed(2)} m (not round)`))].join(', ');
  return `${s.world}: ${s.triangles} triangles; ${s.openings} openings, ${s.junctions.tee} tees, ` +
    `${s.junctions['four-way']} four-ways, ${s.bends} bends; centreline ${s.centreline_length_m.toFixed(2)} m; ` +
    `profile ${profiles}; narrowest ${s.min_clear_m.toFixed(3)} m. Imported in ${(s.read_s + s.extract_s).toFixed(1)} s.`;
}

async function importWorld(event) {
  event.preventDefault();
  const form = $('import-form');
  const file = form.file.files[0];
  $('import-error').textContent = '';
  $('import-summary').textContent = file ? `importing ${file.name} (${(file.size / 1e6).toFixed(1)} MB)...` : '';
  if (!file) return;
  $('import-start').disabled = true;
  try {
    const summary = await uploadWorld(file, form.name.value, form.unit.value, form.up.value);
    $('import-summary').textContent = importSummary(summary);
    await loadWorlds(summary.world);
  } catch (e) {
    $('import-summary').textContent = '';
    $('import-error').textContent = e.message;
  } finally {
    $('import-start').disabled = false;
  }
}

async function selectWorld(name) {
  const w = await api(`/api/worlds/${encodeURIComponent(name)}`);
  state.world = w;
  const openings = w.network.nodes.filter(n => n.type === 'opening').map(n => n.id);
  const route = w.default_plan.via;
  for (const [id, value] of [['plan-entry', route[0]], ['plan-exit', route[route.length - 1]]]) {
    const s = $(id);
    s.innerHTML = openings.length ? openings.map(o => `<option>${o}</option>`).join('') : '<option value="">(room: none)</option>';
    s.disabled = !openings.length;
    if (value) s.value = value;
  }
  $('plan-noise').innerHTML = w.noise_presets.map(n => `<option>${n}</option>`).join('');
  const form = $('plan-form');
  form.d_max_m.value = w.mission.d_max_m;
  form.d_min_m.value = w.mission.d_min_m;
  form.speed_m_s.value = w.mission.speed_m_s;
  planCanvas.setNetwork(w.network);
  await updatePlan();
}

function planRequest() {
  const f = $('plan-form');
  const body = {world: f.world.value, seed: Number(f.seed.value), lidar: f.lidar.checked, noise: f.noise.value,
                d_max_m: Number(f.d_max_m.value), d_min_m: Number(f.d_min_m.value), speed_m_s: Number(f.speed_m_s.value)};
  if (!f.entry.disabled) {
    body.entry = f.entry.value;
    body.exit = f.exit.value;
  }
  return body;
}

// Only the newest request's answer is shown: a world's default plan still on its way must not
// overwrite what the operator has typed since (its refusal, or its own summary).
let planGeneration = 0;

async function updatePlan() {
  const generation = ++planGeneration;
  try {
    const s = await api('/api/plan', {method: 'POST', body: planRequest()});
    if (generation !== planGeneration) return;
    $('plan-error').textContent = '';
    $('plan-summary').textContent = `route ${s.route}: ${s.length_m.toFixed(1)} m; expected mission ${duration(s.expected_mission_s)} ` +
                                    `(baseline ${duration(s.expected_baseline_s)}) of simulated time`;
    planCanvas.setRoute(s.via);
    $('plan-start').disabled = false;
  } catch (e) {
    if (generation !== planGeneration) return;
    // The last good plan's summary would read as this one's: it goes with the error.
    $('plan-summary').textContent = 'no route planned: see below';
    planCanvas.setRoute([]);
    $('plan-error').textContent = e.message;
    $('plan-start').disabled = true;
  }
}

async function startRun(event) {
  event.preventDefault();
  try {
    const run = await api('/api/runs', {method: 'POST', body: planRequest()});
    await refreshRuns();
    watch(run.id);
  } catch (e) {
    $('plan-error').textContent = e.message;
  }
}

// --- live -----------------------------------------------------------------------------------

const liveCanvas = new NetworkCanvas($('live-canvas'));
state.liveCanvas = liveCanvas;

// The whole run's progress from its phases. The two missions run side by side: their mean
// fraction fills the first 85 % (on kunming seed 1 they end about 85 % into the run's wall
// time), then the steps after them (the LiDAR-only peer's last sweeps and report, the pictures).
const kMissionsShare = 0.85;
const kAfterMissions = {'LiDAR-only peer': 0.86, 'rendering': 0.93};
const overall = {value: 0, startedMs: 0, startedAt: 0, missions: {}, times: {}};

function setOverall(value) {
  value = Math.min(1, Math.max(overall.value, value));  // never backwards
  overall.value = value;
  $('live-overall').value = value;
  const now = Date.now();
  if (!overall.startedMs) {
    overall.startedMs = now;
    overall.startedAt = value;
  }
  const done = value - overall.startedAt, elapsed = (now - overall.startedMs) / 1000;
  let eta = '';
  if (value >= 1) eta = 'done';
  else if (done > 0.01 && elapsed > 2) {
    const left = elapsed * (1 - value) / done;
    eta = left < 90 ? `about ${Math.max(1, Math.round(left))} s left` : `about ${Math.round(left / 60)} min left`;
  }
  $('live-eta').textContent = `${Math.round(100 * value)} %` + (eta ? ` · ${eta}` : '');
}

// The route's progress and mission time shown are the cooperative mission's (the creep is what
// the operator watches); both missions' times are listed.
function showMissionTime(d) {
  overall.times[d.mission] = d.mission_time_s;
  if (d.mission === 'cooperative') $('live-progress').value = d.fraction;
  $('live-time').textContent = Object.entries(overall.times).map(([m, t]) => `${m} ${t.toFixed(0)} s`).join(' · ');
}

function missionProgress(mission, fraction) {
  if (!['cooperative', 'baseline'].includes(mission)) return;
  overall.missions[mission] = fraction;
  const f = overall.missions;
  setOverall(kMissionsShare * ((f.cooperative || 0) + (f.baseline || 0)) / 2);
}

async function watch(id) {
  show('live', id);
  state.selected = id;
  state.liveEvents = 0;
  overall.value = 0;
  overall.startedMs = 0;
  overall.missions = {};
  overall.times = {};
  state.liveErrors = {};
  $('live-overall').value = 0;
  $('live-eta').textContent = '-';
  $('live-run').textContent = id;
  $('live-review').disabled = true;
  $('live-events').textContent = '0';
  $('live-frame').removeAttribute('src');
  const run = await api(`/api/runs/${encodeURIComponent(id)}`);
  $('live-status').textContent = run.status;
  $('live-phase').textContent = '-';
  $('live-cancel').disabled = !['queued', 'running'].includes(run.status);
  const world = await api(`/api/worlds/${encodeURIComponent(run.world)}`);
  liveCanvas.setNetwork(world.network);
  if (run.parameters && run.parameters.summary) liveCanvas.setRoute(run.parameters.summary.via);
  if (state.source) state.source.close();
  const source = events(id);
  state.source = source;
  const count = () => { $('live-events').textContent = String(++state.liveEvents); };
  source.addEventListener('status', (e) => {
    count();
    const d = JSON.parse(e.data);
    $('live-status').textContent = d.status + (d.message ? ` (${d.message})` : '');
    if (!['queued', 'running'].includes(d.status)) {
      source.close();
      // The run is over: no phase is running and there is nothing left to cancel.
      $('live-phase').textContent = d.status;
      if (d.status === 'finished') setOverall(1);
      $('live-cancel').disabled = true;
      $('live-review').disabled = false;
      refreshRuns();
    }
  });
  source.addEventListener('phase', (e) => {
    count();
    const phase = JSON.parse(e.data).phase;
    $('live-phase').textContent = phase;
    if (kAfterMissions[phase]) setOverall(kAfterMissions[phase]);
  });
  source.addEventListener('progress', (e) => {
    count();
    const d = JSON.parse(e.data);
    missionProgress(d.mission, d.fraction);
    showMissionTime(d);
  });
  source.addEventListener('live', (e) => {
    count();
    const d = JSON.parse(e.data);
    if (d.mission === 'cooperative') $('live-stage').textContent = d.stage;
    missionProgress(d.mission, d.fraction);
    showMissionTime(d);
    // The map draws the cooperative robots; the table has both missions' rows.
    if (d.mission === 'cooperative') liveCanvas.setRobots(d.robots);
    state.liveErrors[d.mission] = d.robots;
    $('live-errors').tBodies[0].innerHTML = Object.entries(state.liveErrors).flatMap(([mission, robots]) =>
      Object.entries(robots).map(([name, r]) =>
        `<tr><td>${mission} ${name}</td><td>${fmt(r.error_m, 3)}</td><td>${fmt(r.max_error_m, 3)}</td></tr>`)).join('');
  });
  source.addEventListener('frame', (e) => {
    count();
    const d = JSON.parse(e.data);
    $('live-frame').src = fileUrl(id, d.path);
    $('live-frame-caption').textContent = d.path;
  });
}

// --- review ---------------------------------------------------------------------------------

// report.json's schema (web/ui/report.schema.json), fetched once: the review checks each report
// against it and takes the APE table's rows and labels from it.
let reportSchemaPromise = null;
function reportSchema() {
  if (!reportSchemaPromise) {
    reportSchemaPromise = fetch('report.schema.json').then(r => {
      if (!r.ok) throw new Error(`report.schema.json: HTTP ${r.status}`);
      return r.json();
    });
    reportSchemaPromise.catch(() => { reportSchemaPromise = null; });  // tried again next time
  }
  return reportSchemaPromise;
}

function apeTable(report, schema) {
  // Every method the schema declares, in its order; "cooperative" repeats the Leader's row (the
  // paper's table names the Leader the method) and is left out here.
  const methods = Object.entries(schema.properties.methods.properties).filter(([key]) => key !== 'cooperative');
  let html = '<tr><th>method (APE, m)</th><th>rmse</th><th>mean</th><th>median</th><th>std</th><th>min</th><th>max</th></tr>';
  for (const [key, {title}] of methods) {
    const m = report.methods && report.methods[key];
    if (!m || !m.ape) continue;
    const a = m.ape;
    html += `<tr><td>${title}</td><td>${fmt(a.rmse)}</td><td>${fmt(a.mean)}</td><td>${fmt(a.median)}</td><td>${fmt(a.std)}</td><td>${fmt(a.min)}</td><td>${fmt(a.max)}</td></tr>`;
  }
  html += '<tr><td><i>paper: IMU fusion Odom</i></td><td>0.1810</td><td>0.1199</td><td>0.0718</td><td>0.1355</td><td>0.0011</td><td>1.5434</td></tr>';
  html += '<tr><td><i>paper: cooperative (Leader)</i></td><td>0.0681</td><td>0.0472</td><td>0.0391</td><td>0.0490</td><td>0.0008</td><td>0.7131</td></tr>';
  return html;
}

function mapTable(report) {
  const map = report.map || {};
  let html = '<tr><th>map</th><th>points</th><th>surface rmse (m)</th><th>p95 (m)</th><th>ghosting</th><th>coverage</th></tr>';
  for (const key of ['cooperative', 'baseline']) {
    const q = map[key];
    if (!q || q.points === undefined) continue;
    html += `<tr><td>${key}</td><td>${q.points}</td><td>${fmt(q.surface_rmse_m)}</td><td>${fmt(q.surface_p95_m)}</td>` +
            `<td>${(100 * q.ghosting).toFixed(1)} %</td><td>${(100 * q.coverage).toFixed(1)} %</td></tr>`;
    // The same map after a rigid alignment of each tile to the truth: sharp but offset reads as such.
    const l = q.local;
    if (l && l.measured_points !== undefined) {
      html += `<tr class="local"><td>${key}, local (${l.aligned_tiles} of ${l.tiles} ${fmt(l.tile_m, 0)} m tiles aligned)</td>` +
              `<td>${l.measured_points}</td><td>${fmt(l.surface_rmse_m)}</td><td>${fmt(l.surface_p95_m)}</td>` +
              `<td>${(100 * l.ghosting).toFixed(1)} %</td><td>${(100 * l.coverage).toFixed(1)} %</td></tr>`;
      // Where the local figures come from: the worst tiles, each a link to its chainage.
      const worst = (l.worst_tiles || []).slice(0, 3);
      if (key === 'cooperative' && worst.length) {
        html += `<tr class="worst"><td>${key}, worst tiles</td><td colspan="5">` +
                worst.map(t => `<a href="#" class="tile-link" data-chainage="${(0.5 * (t.chainage_m[0] + t.chainage_m[1])).toFixed(1)}">` +
                               // A cube of space (the room's tiles) has no stretch: from = to, the
                               // route's chainage nearest it (LocalMapTile::Cube in map_quality.h).
                               (t.chainage_m[1] > t.chainage_m[0]
                                 ? `${fmt(t.chainage_m[0], 0)}-${fmt(t.chainage_m[1], 0)} m</a>: `
                                 : `cube nearest ${fmt(t.chainage_m[0], 0)} m</a>: `) +
                               `${t.ghost_points} of ${t.measured_points} points ghosted, wall ${t.covered_samples} of ${t.wall_samples} covered`).join('; ') +
                '</td></tr>';
      }
    }
  }
  const icp = map.icp_lidar_only;
  if (icp && icp.ape) {
    const axis = icp.straight_information_along_axis_median;
    html += `<tr><td>LiDAR-only ICP</td><td colspan="5">APE rmse ${fmt(icp.ape.rmse, 3)} m; ${icp.degenerate_frames} of ${icp.frames} sweeps degenerate` +
            (axis !== undefined ? `; information along the axis on straights ${fmt(axis, 4)} (median)` : '') + '</td></tr>';
  }
  const timing = (report.timing || {}).run;
  if (timing && timing.wall_time_s > 0) {
    html += `<tr><td>mapping time</td><td colspan="5">${fmt(timing.mapping_s, 1)} s of the run's ${fmt(timing.wall_time_s, 1)} s ` +
            `(${(100 * timing.mapping_share).toFixed(1)} %)</td></tr>`;
  }
  return html;
}

// The run's quality verdict (report.json "verdict", mission/quality_verdict.h): each figure beside
// its limit, the failed ones first.
function verdictHtml(report) {
  const v = report.verdict;
  if (!v || !v.checks) return '<p class="summary">No quality verdict in this run (made before verdicts were reported).</p>';
  const unit = (c) => c.unit === '%' ? ' %' : (c.unit && c.unit !== 'yes/no' ? ' ' + c.unit : '');
  const yesNo = (c) => c.unit === 'yes/no';
  const value = (c) => yesNo(c) ? (c.value ? 'yes' : 'no') : c.unit === '' ? String(c.value) : fmt(c.value, 4) + unit(c);
  const limit = (c) => yesNo(c) ? 'yes' : `${c.at_most ? '≤' : '≥'} ${c.limit}${unit(c)}`;
  const rows = [...v.checks].sort((a, b) => Number(a.pass) - Number(b.pass))
    .map(c => `<tr class="${c.pass ? 'pass' : 'fail'}"><td>${c.pass ? 'pass' : 'FAIL'}</td><td>${c.check}</td><td>${value(c)}</td><td>${limit(c)}</td></tr>`).join('');
  const head = v.pass ? `Quality verdict: PASS (${v.checks.length} checks)` : `Quality verdict: FAIL (${v.failed} of ${v.checks.length} checks failed)`;
  return `<h3 class="${v.pass ? 'pass' : 'fail'}">${head}</h3><table><tr><th></th><th>check</th><th>value</th><th>limit</th></tr>${rows}</table>`;
}

async function openReview(id) {
  show('review', id);
  state.selected = id;
  refreshRuns();
  const run = await api(`/api/runs/${encodeURIComponent(id)}`);
  state.review = run;
  $('review-run').textContent = `${run.id} (${run.status})`;
  $('review-empty').hidden = true;
  $('review-body').hidden = false;
  const report = run.report || {};
  const finished = run.report !== undefined && run.report !== null;
  for (const [link, path] of [['review-report', 'report'], ['review-observations', 'observations.csv']]) {
    $(link).hidden = !finished;
    $(link).href = withToken(`/api/runs/${encodeURIComponent(id)}/${path}`);
  }
  $('review-verdict').innerHTML = verdictHtml(report);
  let schema = null, problems = [];
  try {
    schema = await reportSchema();
    if (finished) problems = checkAgainstSchema(schema, report);
  } catch (e) {
    problems = [String(e.message || e)];
  }
  if (state.selected !== id) return;  // another run was picked meanwhile
  $('review-schema').hidden = problems.length === 0;
  $('review-schema').textContent = problems.length === 0 ? '' :
    !schema ? `The report's schema could not be read (${problems[0]}): the APE table is not shown.` :
    `This report does not fit report.schema.json (${problems.length} problem${problems.length > 1 ? 's' : ''}; ` +
    `made by another version?): ${problems.slice(0, 3).join('; ')}. Figures it lacks are left out.`;
  $('review-ape').innerHTML = schema ? apeTable(report, schema) : '';
  $('review-map').innerHTML = mapTable(report);
  for (const a of $('review-map').querySelectorAll('a.tile-link')) {
    a.onclick = (e) => { e.preventDefault(); goToChainage(Number(a.dataset.chainage)); };
  }
  const files = run.files || [];
  // Downloads sorted by path; the mesh tiles and live frames (hundreds on a long network) as
  // one count each, the tiles reachable through tiles/tileset.json.
  const grouped = (f) => f.path.startsWith('live/') || f.path.startsWith('tiles/tile_') ||
                         (f.path.startsWith('map/mesh/') && f.path !== 'map/mesh/tiles.json');
  const listed = files.filter(f => !grouped(f)).sort((a, b) => a.path.localeCompare(b.path));
  const tiles = files.filter(f => f.path.startsWith('tiles/tile_'));
  const meshes = files.filter(f => f.path.startsWith('map/mesh/') && f.path !== 'map/mesh/tiles.json');
  const frames = files.filter(f => f.path.startsWith('live/'));
  const mb = (list) => (list.reduce((sum, f) => sum + (f.bytes || 0), 0) / 1e6).toFixed(1);
  $('review-files').innerHTML = listed
    .map(f => `<li><a href="${fileUrl(id, f.path)}" download>${f.path}</a> <small>${f.kind}, ${(f.bytes / 1e6).toFixed(2)} MB</small></li>`).join('') +
    (meshes.length ? `<li>${meshes.length} surface mesh tiles (${mb(meshes)} MB), listed in map/mesh/tiles.json</li>` : '') +
    (tiles.length ? `<li>${tiles.length} GLB tiles of the 3D view (${mb(tiles)} MB), listed in tiles/tileset.json</li>` : '') +
    (frames.length ? `<li>${frames.length} live frames (${mb(frames)} MB) under live/</li>` : '');
  $('review-images').innerHTML = files.filter(f => f.path.startsWith('images/'))
    .map(f => `<a href="${fileUrl(id, f.path)}" target="_blank"><img src="${fileUrl(id, f.path)}" alt="${f.path}" title="${f.path} (click for full size)"></a>`).join('');
  // The route's length: from the run's manifest, else from the plan of a run started here.
  const length = run.route_length_m || (run.parameters && run.parameters.summary ? run.parameters.summary.length_m : 0);
  const slider = $('review-chainage');
  slider.max = String(Math.floor(length || 100));
  slider.value = String(Math.floor((length || 100) / 2));
  updateInterior();
  loadApeSeries(run, length);
  await loadAnnotations();
  await load3d(run);
}

// The error plot's data, fetched beside the rest (kunming's truth takes the server seconds).
async function loadApeSeries(run, length) {
  if (!state.apePlot) state.apePlot = new ApePlot($('review-ape-plot'), $('review-ape-tip'), (s) => goToChainage(s));
  state.apeSeries = null;
  state.apePlot.setSeries([], length);
  state.apePlot.setChainage(Number($('review-chainage').value));
  if (!run.report) return;
  try {
    const data = await api(`/api/runs/${encodeURIComponent(run.id)}/ape-series?points=1500`);
    if (!state.review || state.review.id !== run.id) return;
    state.apeSeries = data.series;
    state.apePlot.setSeries(data.series, length);
  } catch (e) {
    $('review-ape-plot-note').textContent = `no error series: ${e.message}`;
  }
}

// One chainage for the interior picture and the 3D camera: the slider, an annotation clicked.
function goToChainage(s) {
  $('review-chainage').value = String(s);
  if (state.apePlot) state.apePlot.setChainage(Number($('review-chainage').value));
  updateInterior();
  if (state.map3d) state.map3d.goTo(Number($('review-chainage').value));
}

function updateInterior() {
  if (!state.review) return;
  const s = Number($('review-chainage').value);
  $('review-chainage-value').textContent = `${s.toFixed(1)} m`;
  $('review-interior').src = withToken(`/api/runs/${encodeURIComponent(state.review.id)}/snapshot?view=interior&chainage=${s}&size=640x360`);
  // The wall unrolled over 100 m around the chainage (a pipe's; a room has no bore to unroll).
  const length = Number($('review-chainage').max) || 100;
  const from = Math.max(0, Math.min(s - 50, length - 100));
  const unrolled = $('review-unrolled');
  unrolled.hidden = false;
  unrolled.onerror = () => { unrolled.hidden = true; $('review-unrolled-note').textContent = 'none for this run (no pipe bore to unroll, or no map)'; };
  unrolled.src = withToken(`/api/runs/${encodeURIComponent(state.review.id)}/snapshot?view=unrolled&chainage=${from.toFixed(1)}&size=1100x340`);
}

async function load3d(run) {
  const { Map3D } = await import('./map3d.js');
  if (state.map3d) state.map3d.dispose();
  const status = $('review-3d-status');
  state.map3d = new Map3D($('review-3d'), status, (s) => goToChainage(s));
  const has = (p) => (run.files || []).some(f => f.path === p);
  if (!has('tiles/tileset.json')) {
    status.textContent = 'no mesh tiles in this run (run with LiDAR)';
    return;
  }
  try {
    const tileset = await api(fileUrl(run.id, 'tiles/tileset.json'));
    if (!tileset.root.content) {
      status.textContent = 'the map has no surface yet';
      return;
    }
    await state.map3d.load((uri) => fileUrl(run.id, 'tiles/' + uri), tileset);
    if (has('cooperative/leader.tum')) {
      const text = await (await fetch(fileUrl(run.id, 'cooperative/leader.tum'))).text();
      state.map3d.setTrajectory(parseTum(text));
      state.map3d.setAnnotations(state.annotations || []);
    }
  } catch (e) {
    status.textContent = 'could not load the tiles: ' + e.message;
  }
}

async function loadAnnotations() {
  const list = await api(`/api/runs/${encodeURIComponent(state.review.id)}/annotations`);
  state.annotations = list;
  $('annotation-list').innerHTML = list.map(a =>
    `<li data-id="${a.id}">${a.chainage_m.toFixed(1)} m: ${a.note.replace(/[<>&]/g, c => ({'<': '&lt;', '>': '&gt;', '&': '&amp;'}[c]))}` +
    ` <small>${a.created_at}</small> <button data-delete="${a.id}">delete</button></li>`).join('');
  for (const li of document.querySelectorAll('#annotation-list li')) {
    const a = list.find(x => String(x.id) === li.dataset.id);
    li.onclick = (e) => { if (a && e.target.tagName !== 'BUTTON') goToChainage(a.chainage_m); };
  }
  for (const b of document.querySelectorAll('#annotation-list button')) {
    b.onclick = async () => {
      await api(`/api/runs/${encodeURIComponent(state.review.id)}/annotations/${b.dataset.delete}`, {method: 'DELETE'});
      loadAnnotations();
    };
  }
  if (state.map3d) state.map3d.setAnnotations(list);
}

async function addAnnotation(event) {
  event.preventDefault();
  const f = $('annotation-form');
  try {
    await api(`/api/runs/${encodeURIComponent(state.review.id)}/annotations`,
              {method: 'POST', body: {chainage_m: Number(f.chainage_m.value), note: f.note.value}});
    f.note.value = '';
    await loadAnnotations();
  } catch (e) {
    alert(e.message);
  }
}

// --- compare --------------------------------------------------------------------------------

function fillCompare() {
  const finished = state.runs.filter(r => r.status === 'finished');
  for (const id of ['compare-a', 'compare-b']) {
    const s = $(id);
    const keep = s.value;
    s.innerHTML = finished.map(r => `<option value="${r.id}">${r.world} seed ${r.seed} · ${r.id}</option>`).join('');
    if (keep) s.value = keep;
  }
  if (finished.length > 1 && $('compare-a').value === $('compare-b').value) $('compare-b').selectedIndex = 1;
  renderCompare();
}

let compareGeneration = 0;

// The two runs' parameters and headline figures in one table, with B's difference from A (and
// the ratio for errors and times).
function compareTable(runs) {
  if (runs.length < 2) return '';
  const get = (o, path) => path.reduce((x, k) => (x == null ? undefined : x[k]), o);
  const rows = [
    ['world', (r) => r.world],
    ['seed', (r) => r.seed],
    ['noise preset', (r) => get(r, ['report', 'missions', 'cooperative', 'noise'])],
    ['LiDAR', (r) => { const l = get(r, ['parameters', 'lidar']) ?? get(r, ['parameters', 'plan', 'lidar']); return l === undefined ? undefined : (l ? 'on' : 'off'); }],
    ['route length (m)', (r) => r.route_length_m, 1],
    ['creep cycles', (r) => get(r, ['report', 'missions', 'cooperative', 'creep_cycles']), 0],
    ['quality verdict', (r) => { const v = get(r, ['report', 'verdict']); return v ? (v.pass ? 'PASS' : `FAIL (${v.failed})`) : undefined; }],
    ['cooperative Leader APE rmse (m)', (r) => get(r, ['report', 'methods', 'cooperative_leader', 'ape', 'rmse']), 4, true],
    ['cooperative Leader APE max (m)', (r) => get(r, ['report', 'methods', 'cooperative_leader', 'ape', 'max']), 4, true],
    ['cooperative Follower APE rmse (m)', (r) => get(r, ['report', 'methods', 'cooperative_follower', 'ape', 'rmse']), 4, true],
    ['baseline APE rmse (m)', (r) => get(r, ['report', 'methods', 'baseline', 'ape', 'rmse']), 4, true],
    ['map surface rmse (m)', (r) => get(r, ['report', 'map', 'cooperative', 'surface_rmse_m']), 4, true],
    ['map ghosting, local (%)', (r) => { const g = get(r, ['report', 'map', 'cooperative', 'local', 'ghosting']); return g === undefined ? undefined : 100 * g; }, 2, true],
    ['map coverage, local (%)', (r) => { const c = get(r, ['report', 'map', 'cooperative', 'local', 'coverage']); return c === undefined ? undefined : 100 * c; }, 1],
    ['run wall time (s)', (r) => get(r, ['report', 'timing', 'run', 'wall_time_s']), 0, true],
  ];
  const cell = (v, digits) => v === undefined || v === null ? '–' : typeof v === 'number' && digits !== undefined ? fmt(v, digits) : String(v);
  const body = rows.map(([label, value, digits, ratio]) => {
    const [a, b] = runs.map(value);
    let diff = '';
    if (typeof a === 'number' && typeof b === 'number' && digits !== undefined) {
      diff = (b - a >= 0 ? '+' : '') + fmt(b - a, digits);
      if (ratio && a > 0) diff += ` (${(b / a).toFixed(2)}x)`;
    } else if (a !== undefined && b !== undefined && String(a) !== String(b)) {
      diff = 'differs';
    }
    return `<tr><td>${label}</td><td>${cell(a, digits)}</td><td>${cell(b, digits)}</td><td>${diff}</td></tr>`;
  }).join('');
  return `<table class="compare-diff"><tr><th></th><th>A: ${runs[0].id}</th><th>B: ${runs[1].id}</th><th>B − A</th></tr>${body}</table>`;
}

async function renderCompare() {
  // Quick switching started several renders at once, each appending its panels (three showed):
  // only the newest one writes.
  const generation = ++compareGeneration;
  const ids = [$('compare-a').value, $('compare-b').value].filter(Boolean);
  const runs = await Promise.all(ids.map(id => api(`/api/runs/${encodeURIComponent(id)}`)));
  const schema = await reportSchema().catch(() => null);
  if (generation !== compareGeneration) return;
  $('compare-diff').innerHTML = compareTable(runs);
  const body = $('compare-body');
  body.innerHTML = '';
  for (const run of runs) {
    const id = run.id;
    const div = document.createElement('div');
    div.innerHTML = `<h3>${run.world} seed ${run.seed}</h3><small>${run.id}</small>` +
                    `<table>${schema ? apeTable(run.report || {}, schema) : ''}</table><table>${mapTable(run.report || {})}</table>` +
                    ((run.files || []).some(f => f.path === 'images/overview.png') ? `<img class="compare" src="${fileUrl(id, 'images/overview.png')}" width="480">` : '');
    body.appendChild(div);
  }
}

// --- wiring ---------------------------------------------------------------------------------

for (const b of document.querySelectorAll('nav button')) b.onclick = () => show(b.dataset.page);
$('plan-world').onchange = (e) => selectWorld(e.target.value);
$('plan-form').onchange = (e) => { if (e.target.name !== 'world') updatePlan(); };
$('plan-form').onsubmit = startRun;
$('import-form').onsubmit = importWorld;
$('import-file').onchange = (e) => {
  const f = e.target.files[0];
  if (f && !$('import-name').value) $('import-name').value = f.name.replace(/\.[^.]*$/, '').toLowerCase().replace(/[^a-z0-9_-]/g, '-').slice(0, 40);
};
$('live-cancel').onclick = async () => {
  if (!state.selected) return;
  try { await api(`/api/runs/${encodeURIComponent(state.selected)}/cancel`, {method: 'POST'}); } catch (e) { alert(e.message); }
};
$('live-review').onclick = () => openReview(state.selected);
$('review-chainage').oninput = () => {
  $('review-chainage-value').textContent = `${Number($('review-chainage').value).toFixed(1)} m`;
  if (state.apePlot) state.apePlot.setChainage(Number($('review-chainage').value));
};
$('review-chainage').onchange = () => goToChainage(Number($('review-chainage').value));
$('review-3d-reset').onclick = () => { if (state.map3d) state.map3d.reset(); };
$('review-3d-goto').onclick = () => { if (state.map3d) state.map3d.goTo(Number($('review-chainage').value)); };
$('annotation-form').onsubmit = addAnnotation;
$('compare-a').onchange = renderCompare;
$('compare-b').onchange = renderCompare;

await loadWorlds();
await refreshRuns();
setInterval(refreshRuns, 5000);
const wanted = new URLSearchParams(location.search).get('run');
if (wanted) openReview(wanted);
else await follow();
