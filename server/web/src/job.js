// #/job/ID: live progress (polled every second while the job is queued or running), the settle
// outcome, every plot, the downloads, the worker log, the provenance, the neighbours (jobs of
// the study that differ in exactly one swept parameter) and the 3-D view of the packing.
import { json, jobResults, objectUrl, download, text, mapLimited, ApiError } from './api.js';
import { h, num, bar, badge, duration, when, cellText } from './util.js';

const kDownloads = [
  ['results JSON', 'results', 'json'],
  ['contacts CSV', 'contacts?format=csv', 'csv'],
  ['contacts JSON', 'contacts?format=json', 'json'],
  ['contacts LAMMPS dump', 'contacts?format=lammps', 'dump'],
  ['particles CSV', 'particles?format=csv', 'csv'],
  ['particles JSON', 'particles?format=json', 'json'],
  ['particles LAMMPS dump', 'particles?format=lammps', 'dump'],
  ['particles LAMMPS data', 'particles?format=lammps-data', 'data'],
];
/** Largest packing drawn in 3-D without a click. */
const kAutoViewParticles = 20000;

/** Jobs whose sweep differs from `mine` in exactly one key: [{job, key, value}]. */
export function neighbours(mine, jobs) {
  const out = [];
  for (const other of jobs) {
    const a = mine.sweep ?? {}, b = other.sweep ?? {};
    const keys = new Set([...Object.keys(a), ...Object.keys(b)]);
    const differ = [...keys].filter((k) => JSON.stringify(a[k]) !== JSON.stringify(b[k]));
    if (differ.length === 1) out.push({ job: other, key: differ[0], value: b[differ[0]], from: a[differ[0]] });
  }
  return out;
}

function definitionList(pairs) {
  return h('dl', { class: 'kv' }, pairs.filter(([, v]) => v !== undefined && v !== null && v !== '')
    .flatMap(([k, v]) => [h('dt', {}, k), h('dd', {}, v instanceof Node ? v : cellText(v))]));
}

export async function jobPage(ctx, id) {
  const { view } = ctx;
  let job = await json(`/v1/jobs/${id}`);
  const live = h('div', { id: 'live', class: 'live' });
  const outcome = h('div', { id: 'outcome' });
  const plots = h('div', { class: 'plots', id: 'job-plots' });
  const downloads = h('div', { class: 'downloads', id: 'downloads' });
  const logBox = h('pre', { id: 'worker-log', class: 'log' });
  const provenance = h('div', { id: 'provenance' });
  const neighbourBox = h('div', { id: 'neighbours' });
  const viewBox = h('div', { id: 'view3d-box' });
  const cancel = h('button', { type: 'button', class: 'cancel', onclick: async () => {
    cancel.disabled = true;
    try { await json(`/v1/jobs/${id}/cancel`, { method: 'POST' }); } catch (e) { if (!(e instanceof ApiError)) ctx.fail(e); }
  } }, 'cancel the job');
  const studyId = job.studies?.[0];
  view.append(
    h('p', { class: 'crumbs' }, h('a', { href: '#/studies' }, 'studies'), ' / ',
      studyId ? h('a', { href: `#/study/${studyId}` }, 'study') : 'no study', ' / ', `job ${id.slice(0, 10)}`),
    h('h2', {}, `Job ${id.slice(0, 16)}`), live, cancel,
    h('h3', {}, 'Settle outcome'), outcome,
    h('h3', {}, '3-D packing'), viewBox,
    h('h3', {}, 'Plots'), plots,
    h('h3', {}, 'Downloads'), downloads,
    h('h3', {}, 'Neighbours'), h('p', { class: 'muted' }, 'jobs of the study that differ from this one in exactly one swept parameter'), neighbourBox,
    h('h3', {}, 'Provenance'), provenance,
    h('h3', {}, 'Worker log'), h('p', { class: 'muted' }, 'the worker\'s stderr (worker.log), its last MiB'), logBox);

  let last = null;  // the previous poll: step and time, for the step rate
  let rate = null;
  function showLive() {
    const p = job.progress ?? {};
    const now = performance.now() / 1000;
    if (last && p.step > last.step && now > last.t) rate = (p.step - last.step) / (now - last.t);
    if (!last || p.step !== last.step) last = { step: p.step, t: now };
    const n = job.params?.n ?? null;
    const stepsPerSecond = rate ?? (p.particle_steps_per_s && n ? p.particle_steps_per_s / n : null);
    const eta = job.state === 'running' && stepsPerSecond && p.steps_max > p.step ? (p.steps_max - p.step) / stepsPerSecond : null;
    live.replaceChildren(
      h('div', { class: 'live-row' }, badge(job.state), bar(job.state === 'succeeded' ? 1 : p.fraction)),
      definitionList([
        ['step', h('span', { id: 'live-step' }, `${p.step ?? 0} of ${p.steps_max ?? '?'}`)],
        ['kinetic energy', h('span', { id: 'live-ke' }, num(p.ke))],
        ['particle-steps/s', h('span', { id: 'live-pss' }, num(p.particle_steps_per_s, 3))],
        ['ETA (at the time limit; settling ends it sooner)', eta === null ? '' : duration(eta)],
        ['wall time', duration(job.wall_s)],
        ['error', job.error ? JSON.stringify(job.error) : ''],
      ]));
    live.dataset.step = String(p.step ?? 0);
    cancel.hidden = !(job.state === 'queued' || job.state === 'running');
  }

  async function showLog() {
    const t = await text(`/v1/jobs/${id}/log`);
    logBox.textContent = t === null ? '(no worker log yet)' : t || '(empty: the worker wrote nothing to stderr)';
  }

  function showProvenance(results) {
    const run = results?.run ?? {};
    provenance.replaceChildren(definitionList([
      ['identity hash', h('code', {}, job.hash)],
      ['engine', run.engine ? `${run.engine} ${run.engine_version ?? ''}` : ''],
      ['engine version (identity)', job.engine_version],
      ['executor', job.executor],
      ['executor request', job.executor_request],
      ['Slurm job', job.slurm_job_id],
      ['attempts', job.attempts],
      ['worker pid', job.worker_pid],
      ['created', when(job.created_at)],
      ['started', when(job.started_at)],
      ['finished', when(job.finished_at)],
      ['threads', run.threads],
      ['LAMMPS', run.lammps_version ? `${run.lammps_version}, ${run.mpi_ranks} ranks: ${run.command}` : ''],
    ]), h('details', { open: true }, h('summary', {}, 'spec (canonical parameters)'), h('pre', {}, JSON.stringify(job.params, null, 2))),
    job.analysis ? h('details', {}, h('summary', {}, 'analysis'), h('pre', {}, JSON.stringify(job.analysis, null, 2))) : '',
    run.model ? h('details', {}, h('summary', {}, 'run'), h('pre', {}, JSON.stringify(run, null, 2))) : '');
  }

  async function showNeighbours() {
    if (!studyId) { neighbourBox.replaceChildren(h('p', { class: 'muted' }, 'this job belongs to no study')); return; }
    const study = await json(`/v1/studies/${studyId}`);
    const mine = study.jobs.find((j) => j.id === id);
    const list = mine ? neighbours(mine, study.jobs) : [];
    neighbourBox.replaceChildren(list.length ? h('ul', {}, list.map((n) => h('li', {},
      h('a', { href: `#/job/${n.job.id}` }, `${n.key} = ${cellText(n.value)}`), ` (here ${cellText(n.from)}) `, badge(n.job.state))))
      : h('p', { class: 'muted' }, 'none'));
  }

  async function showFinished() {
    const results = job.state === 'succeeded' ? await jobResults(id) : null;
    const pk = results?.packing;
    outcome.replaceChildren(pk ? definitionList([
      ['settled', h('span', { id: 'settled' }, pk.settled ? 'yes' : 'no')],
      ['criterion', pk.settle_criterion],
      ['time [tau]', num(pk.time)],
      ['steps', results.run?.steps],
      ['phi (bulk)', num(pk.phi_bulk)],
      ['z (mean)', num(pk.z_mean)],
      ['z without rattlers', num(pk.z_mean_no_rattlers)],
      ['beta of P(f_n)', num(results.statistics?.pfn?.fit?.beta)],
      ['contacts', pk.contacts],
      ['warnings', (results.warnings ?? []).length
        ? h('ul', { id: 'warnings' }, results.warnings.map((w) => h('li', {}, w)))
        : h('span', { id: 'warnings', class: 'muted' }, 'none')],
    ]) : h('p', { class: 'muted' }, job.state === 'succeeded' ? 'no stored result' : `the job is ${job.state}`));
    showProvenance(results);
    if (job.state !== 'succeeded') return;
    const names = (await json(`/v1/jobs/${id}/plots`)).plots;
    const figures = await mapLimited(names, 4, async (name) => h('figure', {},
      h('img', { src: await objectUrl(`/v1/jobs/${id}/plots/${name}.svg`), alt: name, class: 'plot' }),
      h('figcaption', {}, name)));
    plots.replaceChildren(...(figures.length ? figures : [h('p', { class: 'muted' }, 'no plots')]));
    downloads.replaceChildren(...kDownloads.map(([label, path, ext]) => {
      const url = `/v1/jobs/${id}/${path}`;
      return h('a', { href: url, class: 'download', onclick: (ev) => {
        ev.preventDefault();
        download(url, `${id.slice(0, 12)}-${path.replace(/\?format=/, '.').replace(/=/g, '-')}.${ext}`).catch(ctx.fail);
      } }, label);
    }));
    // three.js (0.7 MB) is loaded only by the pages that draw a packing
    const start = () => import('./view3d.js').then((m) => m.packingView(viewBox, id, results?.params ?? job.params)).catch(ctx.fail);
    if ((pk?.n ?? 0) + (pk?.frozen ?? 0) <= kAutoViewParticles) await start();
    else viewBox.replaceChildren(h('button', { type: 'button', onclick: start }, `draw ${pk.n} particles`));
  }

  showLive();
  showProvenance(null);
  await Promise.all([showLog(), showNeighbours()]);
  document.body.dataset.page = 'job';
  const ended = () => !(job.state === 'queued' || job.state === 'running');
  if (ended()) {
    await showFinished();
    view.dataset.complete = 'true';
    return;
  }
  outcome.replaceChildren(h('p', { class: 'muted' }, 'the job has not ended yet'));
  let polls = 0;
  ctx.every(1000, async () => {
    job = await json(`/v1/jobs/${id}`);
    if (!ctx.alive()) return false;
    showLive();
    if (++polls % 3 === 0 || ended()) await showLog();
    if (ended()) {
      await Promise.all([showFinished(), showNeighbours()]);
      view.dataset.complete = 'true';
      return false;
    }
    return true;
  });
}
