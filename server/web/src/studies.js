// #/studies: every study (newest first) with its job counts and progress, filters, the submit
// form (POST /v1/studies, the API's field error shown beside the text) and cancel.
import { json, mapLimited, ApiError } from './api.js';
import { h, when, bar, badge, dataTable } from './util.js';

const kStates = ['queued', 'running', 'succeeded', 'failed', 'cancelled'];
const kExample = {
  name: 'example',
  base: { scene: 'periodic-flat', n: 200, box: [6, 6], settle: { max_time: 3 } },
  sweep: { mu: [0.1, 0.5], seed: [1, 2] },
};

/** The queued or running jobs of a study (GET /v1/studies/{id}). */
function pendingJobs(study) {
  return study.jobs.filter((j) => j.state === 'queued' || j.state === 'running');
}

/** Mean progress of a study's jobs (ended jobs count as done). */
function progressOf(study) {
  if (!study.jobs.length) return 0;
  const done = (j) => (['succeeded', 'failed', 'cancelled'].includes(j.state) ? 1 : j.progress ?? 0);
  return study.jobs.reduce((s, j) => s + done(j), 0) / study.jobs.length;
}

/** Cancels every queued or running job of a study; returns how many were cancelled. */
export async function cancelStudy(study) {
  const results = await mapLimited(pendingJobs(study), 4, async (j) => {
    try {
      await json(`/v1/jobs/${j.id}/cancel`, { method: 'POST' });
      return 1;
    } catch (e) {
      if (e instanceof ApiError && e.status === 409) return 0;  // it ended meanwhile
      throw e;
    }
  });
  return results.reduce((a, b) => a + b, 0);
}

export async function studiesPage(ctx) {
  const { view } = ctx;
  const kind = h('select', { id: 'filter-kind' }, h('option', { value: '' }, 'any kind'));
  const state = h('select', { id: 'filter-state' }, h('option', { value: '' }, 'any state'),
    kStates.map((s) => h('option', { value: s }, s)));
  let studies = [];
  const table = dataTable([
    { key: 'name', label: 'name', render: (s) => h('a', { href: `#/study/${s.id}` }, s.name || s.id) },
    { key: 'kind', label: 'kind', value: (s) => s.kind },
    { key: 'created_at', label: 'created', render: (s) => when(s.created_at) },
    { key: 'state', label: 'state', render: (s) => badge(s.state) },
    ...kStates.map((st) => ({ key: st, label: st, class: 'n', value: (s) => s.counts[st] })),
    { key: 'progress', label: 'progress', value: (s) => s.progress, render: (s) => bar(s.progress) },
    { key: 'actions', label: '', value: () => '', render: (s) => pendingJobs(s).length
      ? h('button', { type: 'button', class: 'cancel', onclick: async (ev) => {
        ev.target.disabled = true;
        try { await cancelStudy(s); await refresh(); } catch (e) { ctx.fail(e); }
      } }, 'cancel') : '' },
  ], { id: 'studies-table', filterPlaceholder: 'filter by name…', rowAttrs: (s) => ({ dataset: { study: s.id } }) });

  function show() {
    const k = kind.value, st = state.value;
    table.setRows(studies.filter((s) => (!k || s.kind === k) && (!st || s.state === st || s.counts[st] > 0)));
  }
  kind.addEventListener('change', show);
  state.addEventListener('change', show);

  const cache = new Map();  // ended studies do not change: their details are fetched once
  async function refresh() {
    const list = (await json('/v1/studies?limit=1000')).studies;
    studies = await mapLimited(list, 8, async (s) => {
      const known = cache.get(s.id);
      if (known && !pendingJobs(known).length) return known;
      const d = await json(`/v1/studies/${s.id}`);
      const study = { ...d, kind: d.spec?.kind ?? 'sweep', progress: progressOf(d) };
      cache.set(s.id, study);
      return study;
    });
    studies.sort((a, b) => b.created_at - a.created_at || a.name.localeCompare(b.name));
    const kinds = [...new Set(studies.map((s) => s.kind))].sort();
    const chosen = kind.value;
    kind.replaceChildren(h('option', { value: '' }, 'any kind'), kinds.map((k) => h('option', { value: k }, k)));
    kind.value = chosen;
    if (!ctx.alive()) return false;
    show();
    return studies.some((s) => pendingJobs(s).length);
  }

  const spec = h('textarea', { id: 'study-spec', rows: 10, spellcheck: 'false' },
    JSON.stringify(kExample, null, 2));
  const message = h('div', { id: 'submit-message', role: 'status' });
  const submit = h('button', { type: 'submit', id: 'submit-study' }, 'Submit study');
  const form = h('form', { id: 'submit-form', class: 'submit' },
    h('h3', {}, 'Submit a study'),
    h('p', { class: 'muted' }, 'Paste a study spec (JSON: name, base, sweep, analysis, executor); it is sent as is to POST /v1/studies.'),
    h('div', { class: 'submit-row' }, spec, message), submit);
  form.addEventListener('submit', async (event) => {
    event.preventDefault();
    message.replaceChildren();
    message.className = '';
    submit.disabled = true;
    try {
      const r = await json('/v1/studies', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: spec.value });
      message.className = 'ok';
      message.append(h('p', {}, `${r.created ? 'Submitted' : 'Already known'}: `,
        h('a', { href: `#/study/${r.id}` }, r.name || r.id),
        ` (${r.new_jobs} new, ${r.reused_jobs} reused jobs)`));
      await refresh();
    } catch (e) {
      if (!(e instanceof ApiError)) throw e;
      message.className = 'error';
      message.append(h('p', { class: 'error', id: 'submit-error' },
        e.field ? h('code', { class: 'field' }, e.field) : '', e.field ? ': ' : '', e.message));
    } finally {
      submit.disabled = false;
    }
  });

  view.append(h('h2', {}, 'Studies'),
    h('div', { class: 'filters' }, kind, state), table.element, form);
  await refresh();
  view.dataset.rendered = String(performance.now());
  document.body.dataset.page = 'studies';
  ctx.every(2500, async () => { await refresh(); return ctx.alive(); });
}
