// The dashboard's entry: hash routes (#/studies, #/study/ID, #/job/ID, #/sql), the token form,
// and the life of a page (each page returns a function that stops its polling).
import { AuthRequired, json, setToken, token } from './api.js';
import { h, errorBox } from './util.js';
import { studiesPage } from './studies.js';
import { studyPage } from './study.js';
import { jobPage } from './job.js';
import { sqlPage } from './sql.js';

const main = document.getElementById('main');
const login = document.getElementById('login');
let stopPage = null;
let generation = 0;

/** Shows the token form and hides every piece of data. */
function askForToken(message = '') {
  if (stopPage) stopPage();
  stopPage = null;
  main.replaceChildren();
  main.hidden = true;
  login.hidden = false;
  document.body.dataset.auth = 'required';
  document.getElementById('login-error').textContent = message;
  document.getElementById('login-token').focus();
}

document.getElementById('login-form').addEventListener('submit', (event) => {
  event.preventDefault();
  setToken(document.getElementById('login-token').value.trim());
  document.getElementById('login-token').value = '';
  route();
});
document.getElementById('logout').addEventListener('click', () => {
  setToken('');
  askForToken();
});

const pages = [
  [/^#\/study\/([0-9a-f]+)$/, (m, ctx) => studyPage(ctx, m[1])],
  [/^#\/job\/([0-9a-f]+)$/, (m, ctx) => jobPage(ctx, m[1])],
  [/^#\/sql$/, (m, ctx) => sqlPage(ctx)],
  [/^#\/studies$/, (m, ctx) => studiesPage(ctx)],
];

/** Renders the page of the current hash. */
async function route() {
  if (stopPage) stopPage();
  stopPage = null;
  const mine = ++generation;
  const hash = location.hash || '#/studies';
  const found = pages.find(([re]) => re.test(hash)) ?? pages[pages.length - 1];
  const view = h('div', { class: 'page', dataset: { route: hash } });
  const timers = new Set();
  const ctx = {
    view,
    /** True while this page is the one shown. */
    alive: () => mine === generation,
    /** Calls fn every `ms` until the page changes (fn returning false stops it). */
    every(ms, fn) {
      const tick = async () => {
        if (mine !== generation) return;
        let again = true;
        try { again = (await fn()) !== false; } catch (e) { fail(e); again = false; }
        if (again && mine === generation) timers.add(setTimeout(tick, ms));
      };
      timers.add(setTimeout(tick, ms));
    },
    fail,
  };
  function fail(e) {
    if (mine !== generation) return;
    if (e instanceof AuthRequired) askForToken(token() ? 'the token was refused' : '');
    else view.append(errorBox(e));
  }
  document.querySelectorAll('nav a').forEach((a) =>
    a.classList.toggle('active', hash.startsWith(`#/${a.dataset.nav}`)));
  try {
    // nothing is shown before the API accepts the token
    const health = await json('/healthz');
    if (mine !== generation) return;
    login.hidden = true;
    main.hidden = false;
    document.body.dataset.auth = 'ok';
    document.getElementById('logout').hidden = !token();
    document.getElementById('server-state').textContent =
      `granulard ${health.version} · engine ${health.engine_version} · ${health.workers_running} running`;
    main.replaceChildren(view);
    stopPage = () => timers.forEach(clearTimeout);
    await found[1](hash.match(found[0]) ?? [], ctx);
  } catch (e) {
    fail(e);
  }
}

window.addEventListener('hashchange', route);
route();
