// #/sql: the read-only SQL console over GET /v1/query; results as a table and a CSV download.
import { json, saveUrl, ApiError } from './api.js';
import { h, dataTable, toCsv } from './util.js';

const kExamples = [
  ['jobs by state', 'SELECT state, count(*) AS jobs FROM jobs GROUP BY state ORDER BY jobs DESC'],
  ['tables', "SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name"],
];

export async function sqlPage(ctx) {
  const { view } = ctx;
  const sql = h('textarea', { id: 'sql-text', rows: 5, spellcheck: 'false' }, kExamples[0][1]);
  const run = h('button', { type: 'submit', id: 'sql-run' }, 'Run');
  const csv = h('button', { type: 'button', id: 'sql-csv', disabled: true }, 'Download CSV');
  const status = h('p', { id: 'sql-status', class: 'muted' });
  const out = h('div', { id: 'sql-result' });
  let last = null;
  const form = h('form', { id: 'sql-form' }, sql, h('div', {}, run, ' ', csv,
    ' examples: ', kExamples.map(([label, text]) => h('a', { href: '#/sql', class: 'example', onclick: (e) => {
      e.preventDefault();
      sql.value = text;
    } }, label, ' '))), status);
  form.addEventListener('submit', async (event) => {
    event.preventDefault();
    run.disabled = true;
    out.replaceChildren();
    status.className = 'muted';
    const started = performance.now();
    try {
      const r = await json(`/v1/query?sql=${encodeURIComponent(sql.value)}`);
      last = r;
      const table = dataTable(r.columns.map((c, k) => ({ key: String(k), label: c, value: (row) => row[k] })), { id: 'sql-table' });
      table.setRows(r.rows);
      out.append(table.element);
      status.textContent = `${r.row_count} rows in ${((performance.now() - started) / 1000).toFixed(2)} s` +
        (r.truncated ? ' — truncated at the row cap' : '');
      csv.disabled = false;
    } catch (e) {
      if (!(e instanceof ApiError)) throw e;
      status.className = 'error';
      status.textContent = `${e.status} ${e.code}: ${e.message}`;
      csv.disabled = true;
    } finally {
      run.disabled = false;
    }
  });
  csv.addEventListener('click', () => {
    if (!last) return;
    saveUrl(URL.createObjectURL(new Blob([toCsv(last.columns, last.rows)], { type: 'text/csv' })), 'query.csv');
  });
  view.append(h('h2', {}, 'SQL console'),
    h('div', { class: 'rules' },
      h('p', {}, 'One read-only statement against the daemon\'s SQLite store, run by GET /v1/query:'),
      h('ul', {},
        h('li', {}, 'only SELECT (and WITH … SELECT): the connection is read-only and an authorizer allows reading tables and calling functions only; writes, PRAGMA, ATTACH and schema changes are refused with 403'),
        h('li', {}, 'a time limit (granulard --query-timeout, default 2 s) and a row cap (--query-max-rows, default 10 000); a result cut at the cap says "truncated"'),
        h('li', {}, 'the "tables" example lists the tables; docs/ describes their columns'))),
    form, out);
  document.body.dataset.page = 'sql';
}
