// Small DOM and formatting helpers shared by the pages.

/** Creates an element: h('a', {href: '#'}, 'text', child). `on*` attributes add listeners. */
export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs ?? {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key.startsWith('on') && typeof value === 'function') el.addEventListener(key.slice(2), value);
    else if (key === 'class') el.className = value;
    else if (key === 'dataset') Object.assign(el.dataset, value);
    else if (value === true) el.setAttribute(key, '');
    else el.setAttribute(key, String(value));
  }
  for (const child of children.flat()) {
    if (child === undefined || child === null || child === false) continue;
    el.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return el;
}

/** A number in at most `digits` significant digits; '' for null. */
export function num(value, digits = 4) {
  if (value === null || value === undefined || Number.isNaN(value)) return '';
  if (typeof value !== 'number') return String(value);
  if (Number.isInteger(value) && Math.abs(value) < 1e7) return String(value);
  const a = Math.abs(value);
  if (a !== 0 && (a < 1e-3 || a >= 1e7)) return value.toExponential(digits - 1);
  return String(Number(value.toPrecision(digits)));
}

/** "mean ± stderr" of an aggregate {mean, stderr, n}; the mean alone for n = 1. */
export function pm(aggregate, digits = 4) {
  if (!aggregate || typeof aggregate !== 'object' || aggregate.mean === null) return '';
  if (!(aggregate.n > 1) || aggregate.stderr === null) return num(aggregate.mean, digits);
  return `${num(aggregate.mean, digits)} ± ${num(aggregate.stderr, 2)}`;
}

/** A Unix time in seconds as local "YYYY-MM-DD HH:MM:SS". */
export function when(seconds) {
  if (!seconds) return '';
  const d = new Date(seconds * 1000);
  const p = (n) => String(n).padStart(2, '0');
  return `${d.getFullYear()}-${p(d.getMonth() + 1)}-${p(d.getDate())} ${p(d.getHours())}:${p(d.getMinutes())}:${p(d.getSeconds())}`;
}

/** A duration in seconds as "1 h 02 min", "3 min 05 s", "4.2 s". */
export function duration(seconds) {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return '';
  if (seconds < 60) return `${num(seconds, 2)} s`;
  const s = Math.round(seconds);
  if (s < 3600) return `${Math.floor(s / 60)} min ${String(s % 60).padStart(2, '0')} s`;
  return `${Math.floor(s / 3600)} h ${String(Math.floor((s % 3600) / 60)).padStart(2, '0')} min`;
}

/** A progress bar for a fraction in [0, 1]. */
export function bar(fraction) {
  const f = Math.max(0, Math.min(1, fraction ?? 0));
  const fill = h('span', { class: 'fill' });
  fill.style.width = `${(100 * f).toFixed(1)}%`;  // CSSOM, which the page's CSP allows
  return h('span', { class: 'bar', title: `${(100 * f).toFixed(1)} %` }, fill,
    h('span', { class: 'label' }, `${(100 * f).toFixed(0)} %`));
}

/** A state badge. */
export function badge(state) {
  return h('span', { class: `badge state-${state}` }, state);
}

/** A value as a JSON-ish cell text (objects compact). */
export function cellText(value) {
  if (value === null || value === undefined) return '';
  if (typeof value === 'number') return num(value);
  if (typeof value === 'object') return JSON.stringify(value);
  return String(value);
}

/** CSV text of columns and rows (RFC 4180 quoting). */
export function toCsv(columns, rows) {
  const quote = (v) => {
    const s = v === null || v === undefined ? '' : typeof v === 'object' ? JSON.stringify(v) : String(v);
    return /[",\n\r]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
  };
  return [columns.map(quote).join(','), ...rows.map((r) => r.map(quote).join(','))].join('\n') + '\n';
}

/**
 * A sortable, filterable table. `columns`: [{key, label, value(row) -> sortable value,
 * render(row) -> Node|string}]. Clicking a header sorts (again: reverses); the filter input
 * keeps rows whose text contains every word typed. Returns {element, setRows(rows)}.
 */
export function dataTable(columns, { filterPlaceholder = 'filter…', id, rowAttrs } = {}) {
  let rows = [];
  let sortKey = null;
  let sortDir = 1;
  const filter = h('input', { type: 'search', class: 'filter', placeholder: filterPlaceholder });
  const thead = h('thead');
  const tbody = h('tbody');
  const table = h('table', { class: 'data', id }, thead, tbody);
  const count = h('span', { class: 'muted count' });
  const valueOf = (c, r) => (c.value ? c.value(r) : r[c.key]);
  const textOf = (c, r) => cellText(valueOf(c, r));

  function header() {
    thead.replaceChildren(h('tr', {}, columns.map((c) => h('th', {
      class: c.key === sortKey ? (sortDir > 0 ? 'sorted asc' : 'sorted desc') : '',
      title: 'sort', dataset: { key: c.key },
      onclick: () => { sortDir = sortKey === c.key ? -sortDir : 1; sortKey = c.key; render(); },
    }, c.label))));
  }
  function render() {
    header();
    const words = filter.value.toLowerCase().split(/\s+/).filter(Boolean);
    let shown = rows.filter((r) => {
      if (!words.length) return true;
      const text = columns.map((c) => textOf(c, r)).join(' ').toLowerCase();
      return words.every((w) => text.includes(w));
    });
    if (sortKey) {
      const c = columns.find((x) => x.key === sortKey);
      shown = [...shown].sort((a, b) => {
        const x = valueOf(c, a), y = valueOf(c, b);
        if (x === y) return 0;
        if (x === null || x === undefined || x === '') return 1;
        if (y === null || y === undefined || y === '') return -1;
        if (typeof x === 'number' && typeof y === 'number') return sortDir * (x - y);
        return sortDir * String(x).localeCompare(String(y), undefined, { numeric: true });
      });
    }
    tbody.replaceChildren(...shown.map((r) => h('tr', rowAttrs ? rowAttrs(r) : {},
      columns.map((c) => h('td', { class: c.class }, c.render ? c.render(r) : textOf(c, r))))));
    count.textContent = `${shown.length} of ${rows.length}`;
  }
  filter.addEventListener('input', render);
  return {
    element: h('div', { class: 'table-wrap' }, h('div', { class: 'table-tools' }, filter, count), table),
    filter,
    setRows(next) { rows = next; render(); },
  };
}

/** Lays out an error next to whatever failed. */
export function errorBox(error) {
  return h('p', { class: 'error' }, error?.field ? `${error.field}: ${error.message}` : String(error?.message ?? error));
}
