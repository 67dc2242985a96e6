// #/study/ID: the parameter table (one column per swept parameter, one row per job, with the
// job's phi, z, beta and its group's mean ± standard error over seeds), the study plots and a
// scatter of any two fields across the sweep.
import { json, jobResults, mapLimited, objectUrl, ApiError } from './api.js';
import { h, pm, bar, badge, duration, dataTable } from './util.js';
import { cancelStudy } from './studies.js';
import { scatterPlot } from './scatter.js';

/** The per-job result fields offered in the table and the scatter: label → getter. */
export const kResultFields = {
  phi_bulk: (r) => r?.packing?.phi_bulk,
  z_mean: (r) => r?.packing?.z_mean,
  z_mean_no_rattlers: (r) => r?.packing?.z_mean_no_rattlers,
  beta: (r) => r?.statistics?.pfn?.fit?.beta,
  beta_partial: (r) => r?.statistics?.pfn_partial?.fit?.beta,
  beta_t: (r) => r?.statistics?.pft?.fit?.beta,
  coulomb_fraction: (r) => r?.packing?.coulomb_fraction,
  rattler_fraction: (r) => r?.packing?.rattler_fraction,
  height: (r) => r?.packing?.height,
  contacts: (r) => r?.packing?.contacts,
  settle_time: (r) => r?.packing?.time,
  steps: (r) => r?.run?.steps,
  wall_s: (r) => r?.run?.wall_s,
  particle_steps_per_s: (r) => r?.run?.particle_steps_per_s,
};

/** The same fields in a study group's aggregate ({mean, stderr, n}). */
const kGroupFields = {
  phi_bulk: (g) => g?.packing?.phi_bulk,
  z_mean: (g) => g?.packing?.z_mean,
  beta: (g) => g?.statistics?.pfn?.fit?.beta,
};

/** The swept parameters of a study, in the order its jobs first name them. */
function sweptKeys(jobs) {
  const keys = [];
  for (const j of jobs) for (const k of Object.keys(j.sweep ?? {})) if (!keys.includes(k)) keys.push(k);
  return keys;
}

export async function studyPage(ctx, id) {
  const { view } = ctx;
  const jobsRequest = json(`/v1/jobs?study=${id}&limit=10000`);  // both at once
  jobsRequest.catch(() => {});  // a failure is reported where it is awaited
  const study = await json(`/v1/studies/${id}`);
  const keys = sweptKeys(study.jobs);
  const sweepOf = new Map(study.jobs.map((j) => [j.id, j.sweep ?? {}]));
  const results = new Map();
  let groups = [];
  let jobs = [];
  const groupOf = new Map();

  const numeric = (v) => (typeof v === 'number' && Number.isFinite(v) ? v : null);
  const columns = [
    ...keys.map((k) => ({ key: `p.${k}`, label: k, value: (j) => sweepOf.get(j.id)?.[k] })),
    { key: 'state', label: 'state', render: (j) => badge(j.state) },
    { key: 'progress', label: 'progress', value: (j) => j.progress?.fraction, render: (j) => bar(j.state === 'succeeded' ? 1 : j.progress?.fraction) },
    { key: 'settled', label: 'settled', value: (j) => {
      const p = results.get(j.id)?.packing;
      return p ? (p.settled ? `yes (${p.settle_criterion})` : `no (${p.settle_criterion})`) : '';
    } },
    { key: 'wall_s', label: 'wall time', value: (j) => j.wall_s, render: (j) => duration(j.wall_s) },
    ...['phi_bulk', 'z_mean', 'beta'].map((f) => ({
      key: f, label: { phi_bulk: 'phi', z_mean: 'z', beta: 'beta' }[f], class: 'n',
      value: (j) => numeric(kResultFields[f](results.get(j.id))),
    })),
    ...['phi_bulk', 'z_mean', 'beta'].map((f) => ({
      key: `g.${f}`, label: `${{ phi_bulk: 'phi', z_mean: 'z', beta: 'beta' }[f]} over seeds`, class: 'n',
      value: (j) => kGroupFields[f](groupOf.get(j.id))?.mean ?? null,
      render: (j) => pm(kGroupFields[f](groupOf.get(j.id))),
    })),
    { key: 'id', label: 'job', render: (j) => h('a', { href: `#/job/${j.id}` }, j.id.slice(0, 10)) },
  ];
  const table = dataTable(columns, { id: 'params-table', rowAttrs: (j) => ({ dataset: { job: j.id } }) });

  const xSel = h('select', { id: 'scatter-x' });
  const ySel = h('select', { id: 'scatter-y' });
  const scatterBox = h('div', { id: 'scatter' });
  const fieldNames = [...keys.map((k) => `param:${k}`), ...Object.keys(kResultFields)];
  for (const sel of [xSel, ySel]) sel.append(...fieldNames.map((f) => h('option', { value: f }, f.replace('param:', ''))));
  xSel.value = keys.find((k) => k !== 'seed') ? `param:${keys.find((k) => k !== 'seed')}` : 'wall_s';
  ySel.value = 'phi_bulk';
  const fieldValue = (f, j) => (f.startsWith('param:') ? sweepOf.get(j.id)?.[f.slice(6)] : kResultFields[f](results.get(j.id)));
  let yChosen = false;  // until the user picks, y is the first field that has values
  ySel.addEventListener('change', () => { yChosen = true; });
  function drawScatter() {
    if (!yChosen) {
      const has = (f) => jobs.some((j) => numeric(fieldValue(f, j)) !== null);
      const first = Object.keys(kResultFields).find(has);
      if (first) ySel.value = first;
    }
    const points = jobs.map((j) => ({ x: numeric(fieldValue(xSel.value, j)), y: numeric(fieldValue(ySel.value, j)), id: j.id }))
      .filter((p) => p.x !== null && p.y !== null);
    scatterBox.replaceChildren(scatterPlot(points, xSel.selectedOptions[0]?.textContent, ySel.selectedOptions[0]?.textContent,
      (p) => { location.hash = `#/job/${p.id}`; }));
  }
  xSel.addEventListener('change', drawScatter);
  ySel.addEventListener('change', drawScatter);

  const summary = h('p', { class: 'summary' });
  const cancel = h('button', { type: 'button', class: 'cancel', onclick: async () => {
    cancel.disabled = true;
    try { await cancelStudy(await json(`/v1/studies/${id}`)); await refresh(); } catch (e) { ctx.fail(e); }
  } }, 'cancel the study');
  const plots = h('div', { class: 'plots', id: 'study-plots' });

  view.append(
    h('p', { class: 'crumbs' }, h('a', { href: '#/studies' }, 'studies'), ' / ', study.name || id),
    h('h2', {}, `Study ${study.name || id}`), summary, cancel,
    h('h3', {}, 'Parameters and results'),
    h('p', { class: 'muted' }, 'One row per job; "over seeds": the mean ± standard error of the job\'s group (same swept values but the seed), from /v1/studies/{id}/results.'),
    table.element,
    h('h3', {}, 'Scatter'), h('div', { class: 'filters' }, 'x ', xSel, ' y ', ySel), scatterBox,
    h('h3', {}, 'Study plots'), plots,
    h('details', {}, h('summary', {}, 'spec'), h('pre', {}, JSON.stringify(study.spec, null, 2))));

  async function loadGroups() {
    try {
      const r = await json(`/v1/studies/${id}/results`);
      groups = r.groups ?? [];
      for (const g of groups) for (const j of g.jobs) groupOf.set(j, g);
    } catch (e) {
      if (!(e instanceof ApiError)) throw e;
    }
  }
  async function loadResults() {
    const missing = jobs.filter((j) => j.state === 'succeeded' && !results.has(j.id));
    await mapLimited(missing, 6, async (j) => {
      const r = await jobResults(j.id);
      if (r) results.set(j.id, r);
    });
    return missing.length;
  }
  let plotsShown = false;
  async function loadPlots() {
    const list = (await json(`/v1/studies/${id}/plots`)).plots;
    const figures = await mapLimited(list, 3, async (name) => {
      try {
        const url = await objectUrl(`/v1/studies/${id}/plots/${name}.svg`);
        return h('figure', {}, h('img', { src: url, alt: name, class: 'plot' }), h('figcaption', {}, name));
      } catch (e) {
        if (e instanceof ApiError && e.status === 409) return null;
        throw e;
      }
    });
    const shown = figures.filter(Boolean);
    plots.replaceChildren(...(shown.length ? shown : [h('p', { class: 'muted' }, 'no plot yet: a study plot needs a succeeded job')]));
    plotsShown = shown.length > 0;
  }

  let firstJobs = jobsRequest;
  async function refresh() {
    jobs = (await (firstJobs ?? json(`/v1/jobs?study=${id}&limit=10000`))).jobs;
    firstJobs = null;
    if (!ctx.alive()) return false;
    const counts = {};
    for (const j of jobs) counts[j.state] = (counts[j.state] ?? 0) + 1;
    summary.textContent = `${jobs.length} jobs: ${Object.entries(counts).map(([s, n]) => `${n} ${s}`).join(', ')}; swept: ${keys.join(', ') || 'nothing'}`;
    const pending = jobs.some((j) => j.state === 'queued' || j.state === 'running');
    cancel.hidden = !pending;
    table.setRows(jobs);
    return pending;
  }

  const pending = await refresh();
  view.dataset.rendered = String(performance.now());
  document.body.dataset.page = 'study';
  const complete = async () => {
    const added = await loadResults();
    if (added || !groups.length) await loadGroups();
    if (!ctx.alive()) return;
    table.setRows(jobs);
    drawScatter();
    if (added || !plotsShown) await loadPlots();
  };
  await complete();
  view.dataset.complete = 'true';
  if (pending) {
    ctx.every(2000, async () => {
      const more = await refresh();
      await complete();
      return more;
    });
  }
}

