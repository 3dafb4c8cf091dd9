// The boxdem page: the jobs list, a job's figures and a campaign's statistics, drawn from the
// JSON API and the server's SVG figures. Every text from the service (names, warnings, errors)
// goes into the page as text nodes, never as HTML. With a token-protected service the page asks
// for the token once, keeps it in this tab (sessionStorage) and sends it as an Authorization
// header from its own requests only.
'use strict';

(() => {
  const app = document.getElementById('app');
  const statusEl = document.getElementById('status');
  const tokenForm = document.getElementById('token-form');
  const tokenInput = document.getElementById('token');
  let token = sessionStorage.getItem('boxdem-token') || '';
  let refreshTimer = null;
  let generation = 0; // a newer view cancels the older one's late answers

  class ApiError extends Error {
    constructor(status, message) {
      super(message);
      this.status = status;
    }
  }

  // Elements from plain data: attributes via setAttribute, children as text unless they are
  // nodes already. Links may only point into this page or this server.
  function el(tag, attrs, ...children) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v === null || v === undefined || v === false) continue;
      if (k === 'href' && !(String(v).startsWith('#') || String(v).startsWith('/'))) continue;
      e.setAttribute(k, String(v));
    }
    for (const c of children.flat()) {
      if (c === null || c === undefined) continue;
      e.appendChild(c instanceof Node ? c : document.createTextNode(String(c)));
    }
    return e;
  }

  function showTokenForm() {
    tokenForm.hidden = false;
    tokenInput.focus();
  }

  tokenForm.addEventListener('submit', (ev) => {
    ev.preventDefault();
    token = tokenInput.value.trim();
    tokenInput.value = '';
    sessionStorage.setItem('boxdem-token', token);
    tokenForm.hidden = true;
    route();
  });

  async function api(path, options) {
    const headers = { Accept: 'application/json' };
    if (token) headers.Authorization = 'Bearer ' + token;
    const res = await fetch(path, Object.assign({ headers, cache: 'no-store' }, options || {}));
    if (res.status === 401) {
      showTokenForm();
      throw new ApiError(401, 'this service needs a bearer token: enter it above');
    }
    return res;
  }

  async function getJson(path) {
    const res = await api(path);
    const body = await res.json().catch(() => null);
    if (!res.ok) {
      const detail = body && (body.detail || body.title);
      throw new ApiError(res.status, `${res.status}: ${detail || res.statusText}`);
    }
    return body;
  }

  function fmtEta(s) {
    if (s === null || s === undefined || !isFinite(s)) return '?';
    s = Math.max(0, Math.round(s));
    if (s < 60) return s + 's';
    const m = Math.floor(s / 60);
    if (m < 60) return m + 'm' + String(s % 60).padStart(2, '0') + 's';
    return Math.floor(m / 60) + 'h' + String(m % 60).padStart(2, '0') + 'm';
  }

  function fmt(v, digits) {
    if (v === null || v === undefined || (typeof v === 'number' && !isFinite(v))) return '-';
    if (typeof v !== 'number') return String(v);
    return Number.isInteger(v) ? String(v) : v.toFixed(digits === undefined ? 3 : digits);
  }

  function progressText(p) {
    if (!p) return '';
    const parts = [];
    if (p.phase) parts.push(p.phase);
    if (p.cycles_total) parts.push(`cycle ${p.cycle || 0}/${p.cycles_total}`);
    if (p.percent !== undefined && p.percent !== null) parts.push(Math.floor(p.percent) + '%');
    if (p.eta_s !== undefined && p.eta_s !== null) parts.push('eta ' + fmtEta(p.eta_s));
    return parts.join(' ');
  }

  function countsText(counts) {
    return Object.entries(counts || {}).filter(([, v]) => typeof v === 'number' && v > 0).map(([k, v]) => `${k} ${v}`).join(', ');
  }

  function stateCell(state) {
    return el('td', { class: 'text state-' + state }, state);
  }

  function table(head, rows) {
    return el(
      'table',
      {},
      el('thead', {}, el('tr', {}, head.map((h, i) => el('th', { class: i === 0 ? 'text' : null }, h)))),
      el('tbody', {}, rows),
    );
  }

  function setStatus(text) {
    statusEl.textContent = text;
  }

  function schedule(fn, ms) {
    clearTimeout(refreshTimer);
    refreshTimer = setTimeout(fn, ms);
  }

  function isLive(state) {
    return state === 'queued' || state === 'running' || state === 'cancelling';
  }

  // Figures are the server's SVG documents, parsed as XML and imported: no HTML parsing, and
  // anything active that an SVG could carry is dropped.
  async function loadFigures(listPath, container, gen) {
    const list = await getJson(listPath);
    const figures = list.figures || [];
    container.replaceChildren();
    for (const f of figures) {
      const box = el('div', { class: 'figure', 'data-figure': f.id });
      container.appendChild(box);
      const res = await api(f.href);
      if (gen !== generation) return;
      if (!res.ok) {
        box.appendChild(el('p', { class: 'error' }, `${f.title}: ${res.status}`));
        continue;
      }
      const doc = new DOMParser().parseFromString(await res.text(), 'image/svg+xml');
      const svg = doc.documentElement;
      if (svg.nodeName !== 'svg' || doc.getElementsByTagName('parsererror').length) {
        box.appendChild(el('p', { class: 'error' }, `${f.title}: not an SVG`));
        continue;
      }
      for (const bad of svg.querySelectorAll('script, foreignObject')) bad.remove();
      box.appendChild(document.importNode(svg, true));
    }
    return figures.length;
  }

  async function download(path, filename, button) {
    button.disabled = true;
    try {
      const res = await api(path);
      if (!res.ok) {
        const body = await res.json().catch(() => null);
        throw new ApiError(res.status, `${res.status}: ${(body && body.detail) || res.statusText}`);
      }
      const url = URL.createObjectURL(await res.blob());
      const a = el('a', {});
      a.href = url;
      a.download = filename;
      document.body.appendChild(a);
      a.click();
      a.remove();
      setTimeout(() => URL.revokeObjectURL(url), 10000);
    } catch (e) {
      setStatus(String(e.message || e));
    } finally {
      button.disabled = false;
    }
  }

  // ----- views -------------------------------------------------------------------------

  async function jobsView(gen) {
    const data = await getJson('/v1/jobs?limit=100');
    if (gen !== generation) return;
    const jobs = data.jobs || [];
    const samples = {};
    for (const j of jobs) if (j.kind === 'sample' && j.sample_id) samples[j.sample_id] = j;
    const rows = jobs.map((j) => {
      let progress = isLive(j.state) ? progressText(j.progress) : j.finished_at ? 'finished ' + j.finished_at : '';
      const bed = j.kind === 'box_test' && j.state === 'queued' && samples[j.sample_id];
      if (bed && isLive(bed.state)) {
        progress = `waiting for its bed: ${progressText(bed.progress) || bed.state}`;
      }
      const warn = el('td', { class: 'text', 'data-warnings-for': j.id }, j.error ? (j.error.message || j.error.title || 'error') : '');
      return el(
        'tr',
        { 'data-job': j.id },
        el('td', { class: 'text' }, el('a', { href: '#/jobs/' + encodeURIComponent(j.id) }, j.name || j.id)),
        el('td', { class: 'text' }, j.kind),
        stateCell(j.state),
        el('td', { class: 'text' }, progress),
        warn,
        el('td', { class: 'text' }, j.created_at || ''),
      );
    });
    app.replaceChildren(
      el('h1', {}, 'Jobs'),
      jobs.length ? table(['job', 'kind', 'state', 'progress', 'warnings / error', 'created'], rows)
        : el('p', { class: 'muted' }, 'No jobs yet. Submit one with POST /v1/jobs (see the README).'),
    );
    // Warnings live in the summaries: fetch them for the succeeded box tests on screen.
    for (const j of jobs.filter((x) => x.kind === 'box_test' && x.state === 'succeeded').slice(0, 30)) {
      getJson(`/v1/jobs/${encodeURIComponent(j.id)}/summary`).then((s) => {
        if (gen !== generation) return;
        const cell = app.querySelector(`[data-warnings-for="${CSS.escape(j.id)}"]`);
        if (!cell) return;
        const n = (s.warnings || []).length;
        cell.textContent = (s.valid === false ? 'invalid run; ' : '') + (n ? `${n} warning${n > 1 ? 's' : ''}` : '');
      }).catch(() => {});
    }
    if (jobs.some((j) => isLive(j.state))) schedule(route, 3000);
  }

  function summaryBlock(summary) {
    const out = [];
    const valid = summary.valid !== false;
    out.push(el('div', { class: valid ? 'valid' : 'invalid', 'data-valid': String(valid) },
      el('strong', {}, valid ? 'Valid run' : 'Invalid run'),
      valid ? ' (docs/results.md, "A valid run")' : '',
      (summary.invalid_reasons || []).length ? el('ul', {}, summary.invalid_reasons.map((r) => el('li', {}, r))) : null));
    if ((summary.warnings || []).length) {
      out.push(el('div', { class: 'warnings' }, el('strong', {}, 'Warnings'),
        el('ul', {}, summary.warnings.map((w) => el('li', {}, w)))));
    }
    const cols = [
      ['cycle', 'cycle', 0], ['peak_force_kN', 'peak kN', 2], ['permanent_settlement_mm', 'settlement mm', 3],
      ['resilient_displacement_mm', 'resilient mm', 3], ['stiffness_kN_per_mm', 'K kN/mm', 2],
      ['interface_particles_min_load', 'interface min', 0], ['interface_particles_max_load', 'interface max', 0],
      ['max_contact_force_N', 'max force N', 0], ['mean_contact_force_N', 'mean force N', 1],
      ['side_wall_force_kN', 'side wall kN', 2], ['bottom_wall_force_kN', 'bottom wall kN', 2],
      ['sleeper_ballast_load_fraction', 'bypass', 3],
    ];
    const rows = (summary.cycles || []).map((c) => el('tr', {}, cols.map(([k, , d], i) =>
      el('td', { class: i === 0 ? 'text' : null }, fmt(c[k], d)))));
    out.push(el('h2', {}, 'Per cycle'), table(cols.map((c) => c[1]), rows));
    return out;
  }

  async function jobView(id, gen) {
    const job = await getJson('/v1/jobs/' + encodeURIComponent(id));
    if (gen !== generation) return;
    const head = [
      el('h1', {}, job.name || job.id),
      el('p', {}, el('span', { class: 'state-' + job.state, 'data-state': job.state }, job.state), ' ',
        progressText(job.progress), job.campaign_id ? ' - campaign ' : '',
        job.campaign_id ? el('a', { href: '#/campaigns/' + encodeURIComponent(job.campaign_id) }, job.campaign_id) : null),
      el('p', { class: 'muted' }, `${job.id} - ${job.kind} - created ${job.created_at}`,
        job.finished_at ? ` - finished ${job.finished_at}` : ''),
    ];
    if (job.kind === 'box_test' && job.state === 'queued' && job.sample_id) {
      const list = await getJson('/v1/jobs?limit=200');
      const bed = (list.jobs || []).find((j) => j.kind === 'sample' && j.sample_id === job.sample_id);
      if (bed && isLive(bed.state)) head.push(el('p', {}, 'Waiting for its bed: ', el('a', { href: '#/jobs/' + encodeURIComponent(bed.id) }, bed.id), ' ', progressText(bed.progress) || bed.state));
    }
    if (job.error) head.push(el('div', { class: 'invalid' }, el('strong', {}, 'Error: '), job.error.message || job.error.title || JSON.stringify(job.error)));
    head.push(el('details', {}, el('summary', {}, 'Spec'), el('pre', {}, JSON.stringify(job.spec, null, 2))));
    app.replaceChildren(...head);
    if (job.kind !== 'box_test' || job.state !== 'succeeded') {
      if (isLive(job.state)) schedule(route, 3000);
      return;
    }
    const h5 = el('button', { type: 'button' }, 'Download result (HDF5)');
    h5.addEventListener('click', () => download(`/v1/jobs/${encodeURIComponent(id)}/result`, `${id}.h5`, h5));
    const xdmf = el('button', { type: 'button' }, 'Download XDMF (ParaView, beside the HDF5)');
    xdmf.addEventListener('click', () => download(`/v1/jobs/${encodeURIComponent(id)}/result?format=xdmf`, `${id}.xdmf`, xdmf));
    app.appendChild(el('p', {}, h5, xdmf));
    const summary = await getJson(`/v1/jobs/${encodeURIComponent(id)}/summary`);
    if (gen !== generation) return;
    for (const n of summaryBlock(summary)) app.appendChild(n);
    const figs = el('div', { class: 'figures', id: 'figures' });
    app.appendChild(el('h2', {}, 'Figures'));
    app.appendChild(figs);
    const n = await loadFigures(`/v1/jobs/${encodeURIComponent(id)}/figures`, figs, gen);
    if (gen === generation) document.body.setAttribute('data-figures', String(n));
  }

  async function campaignsView(gen) {
    const data = await getJson('/v1/campaigns?limit=100');
    if (gen !== generation) return;
    const list = data.campaigns || [];
    const rows = list.map((c) => el('tr', {},
      el('td', { class: 'text' }, el('a', { href: '#/campaigns/' + encodeURIComponent(c.id) }, c.name || c.id)),
      stateCell(c.state),
      el('td', { class: 'text' }, countsText(c.counts)),
      el('td', { class: 'text' }, countsText(c.preparations)),
      el('td', { class: 'text' }, c.created_at || '')));
    app.replaceChildren(el('h1', {}, 'Campaigns'),
      list.length ? table(['campaign', 'state', 'box tests', 'bed preparations', 'created'], rows)
        : el('p', { class: 'muted' }, 'No campaigns yet (POST /v1/campaigns).'));
    if (list.some((c) => isLive(c.state))) schedule(route, 5000);
  }

  async function campaignView(id, gen) {
    const c = await getJson('/v1/campaigns/' + encodeURIComponent(id));
    if (gen !== generation) return;
    const out = [
      el('h1', {}, c.name || c.id),
      el('p', {}, el('span', { class: 'state-' + c.state, 'data-state': c.state }, c.state),
        ' - box tests: ', countsText(c.counts) || 'none',
        ' - bed preparations: ', countsText(c.preparations) || 'none'),
    ];
    const jobRows = (c.jobs || []).map((j) => el('tr', {},
      el('td', { class: 'text' }, el('a', { href: '#/jobs/' + encodeURIComponent(j.id) }, j.id)),
      el('td', { class: 'text' }, j.kind || ''), el('td', { class: 'text' }, j.variant || ''),
      el('td', {}, fmt(j.seed)), stateCell(j.state)));
    out.push(el('h2', {}, 'Jobs'), table(['job', 'kind', 'variant', 'seed', 'state'], jobRows));
    for (const [variant, r] of Object.entries(c.results || {})) {
      out.push(el('h2', {}, `Variant ${variant}`));
      const runs = r.runs || [];
      if (runs.length) {
        out.push(table(['job', 'seed', 'state', 'valid', 'in the means', 'reasons'], runs.map((run) => el('tr', { class: run.included === false ? 'muted' : null },
          el('td', { class: 'text' }, el('a', { href: '#/jobs/' + encodeURIComponent(run.job_id || '') }, run.job_id || '')),
          el('td', {}, fmt(run.seed)), stateCell(run.state || ''),
          el('td', { class: 'text' }, run.valid === false ? 'no' : run.valid === true ? 'yes' : '-'),
          el('td', { class: 'text' }, run.included === false ? 'no' : 'yes'),
          el('td', { class: 'text' }, (run.invalid_reasons || []).join('; '))))));
      }
      const keys = [['permanent_settlement_mm', 'settlement mm'], ['stiffness_kN_per_mm', 'K kN/mm'], ['interface_particles_max_load', 'interface max']];
      const rows = (r.cycles || []).map((cy) => el('tr', {}, el('td', { class: 'text' }, fmt(cy.cycle)),
        keys.map(([k]) => {
          const s = cy[k] || {};
          const ci = s.ci90 !== undefined && s.ci90 !== null ? ` (90% CI +-${fmt(s.ci90)})` : '';
          return el('td', {}, `${fmt(s.mean)} +- ${fmt(s.std)}${ci} n=${fmt(s.n)}`);
        })));
      out.push(table(['cycle', ...keys.map((k) => k[1] + ': mean +- sd')], rows));
    }
    const figs = el('div', { class: 'figures', id: 'figures' });
    out.push(el('h2', {}, 'Figures'), figs);
    app.replaceChildren(...out);
    const n = await loadFigures(`/v1/campaigns/${encodeURIComponent(id)}/figures`, figs, gen);
    if (gen === generation) document.body.setAttribute('data-figures', String(n));
    if (isLive(c.state)) schedule(route, 5000);
  }

  async function route() {
    clearTimeout(refreshTimer);
    const gen = ++generation;
    document.body.removeAttribute('data-figures');
    const hash = location.hash.replace(/^#/, '') || '/';
    const parts = hash.split('/').filter(Boolean).map(decodeURIComponent);
    try {
      setStatus('');
      if (parts[0] === 'jobs' && parts[1]) await jobView(parts[1], gen);
      else if (parts[0] === 'campaigns' && parts[1]) await campaignView(parts[1], gen);
      else if (parts[0] === 'campaigns') await campaignsView(gen);
      else await jobsView(gen);
      if (gen === generation) document.body.setAttribute('data-ready', '1');
    } catch (e) {
      if (gen !== generation) return;
      app.replaceChildren(el('p', { class: 'error', 'data-error': String(e.status || '') }, String(e.message || e)));
      document.body.setAttribute('data-ready', 'error');
    }
  }

  window.addEventListener('hashchange', route);
  route();
})();
