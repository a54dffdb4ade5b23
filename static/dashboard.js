/* helidyn dashboard: plain JavaScript over the REST API (no build step, no external URLs).
 *
 * Data flow: a loaded system (SI, the API's system schema) plus the control values give the
 * "current system"; every analysis is a POST with {system, asymmetry}.  Live analyses (sweep +
 * modes, time history) run through a channel that keeps at most one request in flight and
 * coalesces inputs that arrive meanwhile into one follow-up request (latest wins); answers carry
 * a sequence number and an older answer never replaces a newer one.  window.helidyn is a small
 * hook for tests and benchmarks (render counters and input-to-plot latencies).
 */
(() => {
  'use strict';

  // ------------------------------------------------------------------ constants
  const UM = 1e6; // m -> µm
  const N_PER_UM = 1e6; // N/µm -> N/m
  const COORDS = ['x', 'y', 'z', 'wx', 'wy', 'u'];
  const DIRS = ['x', 'y', 'z', 'wx', 'wy'];
  const DEFAULT_OUTPUTS = ['z2', 'u2', 'y2', 'wy2'];
  const E_GRID = Array.from({ length: 11 }, (_, i) => i / 20); // 0, 0.05, ..., 0.5
  const PEAK_COARSE_MAX = 500; // points of each coarse sweep of the peak-vs-e study
  const PEAK_REFINE = 21; // points across +-1 grid step around each of the 3 largest maxima
  const REQUEST_TIMEOUT_MS = 30000;
  const LOG_STEPS = 240;
  const PALETTE = ['#0f766e', '#7c3aed', '#e8590c', '#334155', '#c2255c', '#2f9e44', '#1098ad', '#a16207', '#5f3dc4', '#868e96'];
  const TYPE_COLOR = { A: '#d92d20', B: '#1d5fd6', null: '#98a2b3' };
  const FONT_FAMILY = 'system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", "Noto Sans", "Liberation Sans", Arial, sans-serif';

  /** The slider + number controls. `key` is the parameter, `id` the range input's element id. */
  const SLIDERS = [
    { key: 'asymmetry', id: 'asymmetry', group: 'load', label: 'Torque asymmetry', sym: 'e', unit: '–', min: 0, max: 0.5, step: 0.01 },
    { key: 'torque', id: 'input-torque', group: 'load', label: 'Input torque', sym: 'T', unit: 'N·m', min: 0, max: 3000, step: 10 },
    { key: 'helix', id: 'helix-angle', group: 'mesh', label: 'Helix angle', sym: 'β', unit: '°', min: 0, max: 45, step: 0.5 },
    { key: 'km', id: 'mesh-stiffness', group: 'mesh', label: 'Mean mesh stiffness', sym: 'k<sub>m</sub>', unit: 'N/µm', min: 20, max: 2000, log: true, numStep: 5 },
    { key: 'kaRatio', id: 'ka-ratio', group: 'mesh', label: 'Stiffness variation', sym: 'k<sub>a</sub>/k<sub>m</sub>', unit: '–', min: 0, max: 0.5, step: 0.005 },
    { key: 'te', id: 'te-amplitude', group: 'mesh', label: 'Transmission error', sym: 'E', unit: 'µm', min: 0, max: 5, step: 0.05 },
    { key: 'supportScale', id: 'bearing-scale', group: 'support', label: 'Bearing stiffness scale', sym: '', unit: '×', min: 0.1, max: 10, log: true, numStep: 0.05 },
    { key: 'zeta', id: 'damping-ratio', group: 'damping', label: 'Damping ratio', sym: 'ζ', unit: '–', min: 0.002, max: 0.2, log: true, numStep: 0.001 },
  ];

  /** Error keys -> element id of the control (its error element is `${id}-error`). */
  const CONTROL_IDS = Object.fromEntries([
    ...SLIDERS.map((s) => [s.key, s.id]),
    ...DIRS.map((d) => ['dir-' + d, 'bearing-' + d]),
    ['fMin', 'f-min'], ['fMax', 'f-max'], ['nPoints', 'n-points'], ['outputs', 'outputs'], ['thF', 'th-frequency'],
  ]);

  // ------------------------------------------------------------------ state
  const state = {
    base: null, // the loaded system (SI); the controls edit a copy of it
    baseLabel: '',
    refs: null, // reference values of the loaded system that the controls are relative to
    params: {}, // control values in display units
    dirs: {}, // per-direction base bearing stiffness, N/µm
    outputs: DEFAULT_OUTPUTS.slice(),
    colors: new Map(),
    sweepCfg: { fMin: 10, fMax: 5000, n: 500, yLog: false },
    th: { f: 2160, output: 'wy2' },
    peakOutput: 'wy2',
    modes: null, modesKey: null,
    sweep: null, sweepBody: null,
    history: null,
    peak: null,
    selectedMode: null,
    viewer: { available: false, view: null, ctrl: null, timer: 0 },
    errors: new Map(), // source -> [{key, msg}]
  };

  const hook = {
    renderCount: 0, // renders of the sweep plot
    lastRenderMs: null, // input event -> sweep plot updated and painted, ms (latest input in that render)
    lastRenderFromFirstMs: null, // the same from the first input coalesced into that render
    lastPhases: null, // where that time went: queue, api, wait, draw, paint (ms)
    latencies: [],
    renders: { modes: 0, time: 0, peak: 0, df: 0 },
    cacheHits: 0, // sweep answers served from the page's cache (an earlier identical request)
    prefetches: 0, // sweeps fetched ahead, one slider step either side of the last one drawn
    prefetch: true, // set false to measure every step as a fresh computation
    lastSweep: null, // the API's answer shown in the sweep plot
    lastSweepRequest: null, // the body that produced it
    lastInputAt: null,
    renderLog: [], // {seq, asymmetry} of each sweep draw, in order (the last 200)
    viewer: null, // true/false once GET /viewer/ has answered
    ready: false,
    inFlight: () => channels.reduce((n, c) => n + (c.busy ? 1 : 0), 0) + (peakJob.busy ? 1 : 0),
    currentSystem: () => currentSystem(false),
    errors: () => Object.fromEntries([...state.errors].map(([k, v]) => [k, v.slice()])),
  };
  window.helidyn = hook;

  // ------------------------------------------------------------------ helpers
  const $ = (sel) => document.querySelector(sel);
  function el(tag, attrs = {}, html) {
    const node = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs)) {
      if (v === false || v == null) continue;
      if (k === 'class') node.className = v;
      else node.setAttribute(k, v === true ? '' : v);
    }
    if (html != null) node.innerHTML = html;
    return node;
  }
  const esc = (s) => String(s).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' })[c]);
  const clamp = (v, lo, hi) => Math.min(hi, Math.max(lo, v));
  const sig = (v, n = 4) => (Number.isFinite(v) ? String(Number(v.toPrecision(n))) : '–');
  const inputText = (v) => (Number.isFinite(v) ? String(Number(v.toPrecision(7))) : '');
  const fixed = (v, d) => (Number.isFinite(v) ? v.toFixed(d) : '–');
  const twoInputs = () => state.base != null && inputGears(state.base).length === 2;
  const plotlyReady = new Promise((resolve) => {
    if (window.Plotly) resolve();
    else document.addEventListener('DOMContentLoaded', resolve, { once: true }); // deferred scripts run first
  });
  const nextPaint = () => new Promise((resolve) => requestAnimationFrame(() => setTimeout(resolve, 0)));
  const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

  class ApiError extends Error {
    constructor(status, data, text) {
      const detail = data && data.detail;
      super(Array.isArray(detail) ? detail.map((d) => d.msg).join('; ') : String(detail || text || 'HTTP ' + status));
      this.status = status;
      this.items = Array.isArray(detail) ? detail : [];
    }
  }

  /** fetch JSON with a time limit; `signal` aborts it.  Non-2xx answers throw ApiError. */
  async function api(path, body, signal) {
    const ctrl = new AbortController();
    const timer = setTimeout(() => ctrl.abort(), REQUEST_TIMEOUT_MS);
    const onAbort = () => ctrl.abort();
    if (signal) {
      if (signal.aborted) ctrl.abort();
      signal.addEventListener('abort', onAbort, { once: true });
    }
    try {
      const init = { signal: ctrl.signal };
      if (body !== undefined) {
        init.method = 'POST';
        init.headers = { 'Content-Type': 'application/json' };
        init.body = JSON.stringify(body);
      }
      const res = await fetch(path, init);
      const text = await res.text();
      let data = null;
      try { data = text ? JSON.parse(text) : null; } catch (_) { data = null; }
      if (!res.ok) throw new ApiError(res.status, data, text);
      return data;
    } finally {
      clearTimeout(timer);
      if (signal) signal.removeEventListener('abort', onAbort);
    }
  }
  const isAbort = (err) => err && (err.name === 'AbortError' || err.name === 'TimeoutError');

  /** Sweep answers by request body (LRU): shared by the live sweep and the peak-vs-e study. */
  const sweepCache = new Map();
  const SWEEP_CACHE_MAX = 48;
  function sweepRequest(system, asymmetry, cfg, outputs) {
    const body = { system, f_min_hz: cfg.fMin, f_max_hz: cfg.fMax, n_points: cfg.n, outputs };
    if (asymmetry != null) body.asymmetry = asymmetry;
    return body;
  }
  async function cachedSweep(body, signal, info) {
    const key = JSON.stringify(body);
    if (sweepCache.has(key)) {
      const hit = sweepCache.get(key);
      sweepCache.delete(key);
      sweepCache.set(key, hit);
      hook.cacheHits += 1;
      if (info) info.cached = true;
      return hit;
    }
    if (pendingSweeps.has(key)) {
      // a prefetch of this very body is on its way: wait for it rather than ask twice
      if (info) info.prefetched = true;
      try {
        return await pendingSweeps.get(key);
      } catch (err) {
        if (!isAbort(err)) throw err; // (an aborted prefetch: ask anew below)
      }
    }
    const request = api('/api/sweep', body, signal);
    pendingSweeps.set(key, request);
    try {
      const answer = await request;
      sweepCache.set(key, answer);
      if (sweepCache.size > SWEEP_CACHE_MAX) sweepCache.delete(sweepCache.keys().next().value);
      return answer;
    } finally {
      if (pendingSweeps.get(key) === request) pendingSweeps.delete(key);
    }
  }
  const pendingSweeps = new Map(); // request body -> promise of its answer, while it is being fetched

  /**
   * Prefetch: once a slider step has been drawn and the live analyses are idle, fetch the sweeps one
   * slider step either side of it, so that the next keyboard step (or a short drag) is answered from
   * the cache.  Two requests at most per step, one at a time; errors are left to the live path.
   */
  let lastSlider = null;
  let prefetchCtrl = null;
  const decimalsOf = (step) => (String(step).split('.')[1] || '').length;
  function neighbourValues(s) {
    const range = document.getElementById(s.id);
    if (!range) return [];
    const pos = Number(range.value);
    const out = [];
    for (const delta of [1, -1]) {
      if (s.log) {
        const next = pos + delta;
        if (next >= 0 && next <= LOG_STEPS) out.push(sliderVal(s, next));
      } else {
        const next = Number((pos + delta * s.step).toFixed(decimalsOf(s.step)));
        if (next >= s.min && next <= s.max) out.push(next);
      }
    }
    return out;
  }
  function schedulePrefetch() {
    const s = lastSlider;
    if (prefetchCtrl) prefetchCtrl.abort();
    if (!s || !state.sweepBody || !hook.prefetch) return;
    const ctrl = (prefetchCtrl = new AbortController());
    (async () => {
      const t0 = performance.now();
      const live = () => sweepChannel.busy || sweepChannel.dirty || timeChannel.busy || timeChannel.dirty;
      while (live() && performance.now() - t0 < 2000) await sleep(15);
      for (const value of neighbourValues(s)) {
        if (ctrl.signal.aborted || live()) return;
        const saved = state.params[s.key];
        state.params[s.key] = value; // (restored before anything else runs)
        let body = null;
        try {
          const system = currentSystem(false);
          if (system) body = sweepRequest(system, twoInputs() ? state.params.asymmetry : null, state.sweepCfg, state.outputs.slice());
        } finally {
          state.params[s.key] = saved;
        }
        if (!body) continue;
        const key = JSON.stringify(body);
        if (sweepCache.has(key) || pendingSweeps.has(key)) continue;
        hook.prefetches += 1;
        try {
          await cachedSweep(body, ctrl.signal);
        } catch (_) {
          return;
        }
      }
    })();
  }

  /** Draw panels that are off-screen only once they scroll into view. */
  const onScreen = new Map();
  const deferredDraws = new Map();
  const observer = new IntersectionObserver((entries) => {
    for (const entry of entries) {
      onScreen.set(entry.target.id, entry.isIntersecting);
      if (entry.isIntersecting && deferredDraws.has(entry.target.id)) {
        const draw = deferredDraws.get(entry.target.id);
        deferredDraws.delete(entry.target.id);
        draw();
      }
    }
  }, { rootMargin: '120px' });
  function drawWhenVisible(panelId, draw) {
    if (onScreen.get(panelId) === false) {
      deferredDraws.set(panelId, draw);
      return Promise.resolve();
    }
    deferredDraws.delete(panelId);
    return draw();
  }

  function saveFile(name, text, type) {
    const url = URL.createObjectURL(new Blob([text], { type }));
    const a = el('a', { href: url, download: name });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 2000);
  }

  // ------------------------------------------------------------------ the system
  function inputGears(system) {
    const driven = new Set(system.meshes.map((m) => m.driven));
    const seen = [];
    for (const m of system.meshes) if (!driven.has(m.driver) && !seen.includes(m.driver)) seen.push(m.driver);
    return seen;
  }
  const gearOf = (system, name) => system.gears.find((g) => g.name === name);
  const dofNames = (system) => system.gears.flatMap((g) => COORDS.map((c) => c + g.name));

  /** Take a system in: the controls show the first gear's / first mesh's values, relative edits. */
  function adoptSystem(system, label) {
    const base = structuredClone(system);
    const notes = [];
    const inputs = inputGears(base);
    let asymmetry = 0;
    if (inputs.length === 2) {
      const g1 = gearOf(base, inputs[0]);
      const g2 = gearOf(base, inputs[1]);
      const ratio = g1.torque_nm !== 0 ? g2.torque_nm / g1.torque_nm : 1;
      if (ratio >= 0 && ratio <= 1) asymmetry = Math.round((1 - ratio) * 1e10) / 1e10;
      else notes.push(`input torques ${g1.torque_nm} and ${g2.torque_nm} N·m are not (1 − e)·T with e in [0, 1]: e = 0 is used`);
      g2.torque_nm = g1.torque_nm; // the API applies e to the second input
    }
    const ref = base.gears[0];
    const mesh = base.meshes[0];
    const t1 = inputs.length ? gearOf(base, inputs[0]).torque_nm : 0;
    state.base = base;
    state.baseLabel = label;
    state.refs = {
      torque: t1,
      support: { ...ref.support_stiffness_n_per_m },
      km: mesh ? mesh.mean_stiffness_n_per_m : 2e8,
      kaRatio: mesh ? (mesh.stiffness_amplitude_n_per_m || 0) / mesh.mean_stiffness_n_per_m : 0,
      te: mesh ? mesh.te_amplitude_m || 0 : 0,
    };
    state.params = {
      asymmetry,
      torque: t1,
      helix: base.helix_angle_deg,
      km: state.refs.km / N_PER_UM,
      kaRatio: Math.round(state.refs.kaRatio * 1e12) / 1e12,
      te: state.refs.te * UM,
      supportScale: 1,
      zeta: base.damping_ratio ?? 0.02,
    };
    for (const d of DIRS) state.dirs[d] = state.refs.support[d] / N_PER_UM;
    state.initial = { ...state.params, dirs: { ...state.dirs } }; // untouched controls keep the file's values exactly
    const uniform =
      base.gears.every((g) => DIRS.every((d) => g.support_stiffness_n_per_m[d] === ref.support_stiffness_n_per_m[d])) &&
      base.meshes.every((m) => m.mean_stiffness_n_per_m === state.refs.km && (m.te_amplitude_m || 0) === state.refs.te);
    if (!uniform) notes.push(`gears or meshes differ: the controls show gear ${ref.name} and mesh ${mesh ? mesh.driver + '-' + mesh.driven : '–'}; the others scale with them`);
    state.adoptNotes = notes;
  }

  /** Scale `value` of one gear/mesh like the reference moved from `ref` to `target`. */
  const relative = (value, ref, target) => (value === ref ? target : ref !== 0 ? (value * target) / ref : target);

  /** The current system (SI) from the loaded one and the controls; null while an input is not a number. */
  function currentSystem(bakeAsymmetry) {
    const p = state.params;
    if (!state.base) return null;
    for (const s of SLIDERS) if (!Number.isFinite(p[s.key])) return null;
    for (const d of DIRS) if (!Number.isFinite(state.dirs[d])) return null;
    const sys = structuredClone(state.base);
    const refs = state.refs;
    const init = state.initial;
    const moved = (key) => p[key] !== init[key];
    if (moved('helix')) sys.helix_angle_deg = p.helix;
    if (moved('zeta')) sys.damping_ratio = p.zeta;
    const inputs = inputGears(sys);
    for (const g of sys.gears) {
      if (inputs.includes(g.name) && moved('torque')) g.torque_nm = relative(g.torque_nm, refs.torque, p.torque);
      const s = g.support_stiffness_n_per_m;
      for (const d of DIRS) {
        if (state.dirs[d] !== init.dirs[d]) s[d] = relative(s[d], refs.support[d], state.dirs[d] * N_PER_UM);
        if (p.supportScale !== 1) s[d] *= p.supportScale;
      }
      if (p.supportScale !== 1) s.u = (s.u || 0) * p.supportScale;
    }
    for (const m of sys.meshes) {
      const km = moved('km') ? relative(m.mean_stiffness_n_per_m, refs.km, p.km * N_PER_UM) : m.mean_stiffness_n_per_m;
      if (moved('km') || moved('kaRatio')) {
        const ratio = (m.stiffness_amplitude_n_per_m || 0) / m.mean_stiffness_n_per_m;
        m.stiffness_amplitude_n_per_m = (moved('kaRatio') ? relative(ratio, refs.kaRatio, p.kaRatio) : ratio) * km;
      }
      m.mean_stiffness_n_per_m = km;
      if (moved('te')) m.te_amplitude_m = relative(m.te_amplitude_m || 0, refs.te, p.te / UM);
    }
    if (bakeAsymmetry && inputs.length === 2) {
      const g1 = gearOf(sys, inputs[0]);
      gearOf(sys, inputs[1]).torque_nm = (1 - p.asymmetry) * g1.torque_nm;
    }
    return sys;
  }

  /** Common request fields: the system and, for two-input stages, the asymmetry. */
  function analysis(extra) {
    const system = currentSystem(false);
    if (!system) return null;
    const body = { system, ...extra };
    if (twoInputs()) body.asymmetry = state.params.asymmetry;
    return body;
  }

  // ------------------------------------------------------------------ errors
  /** Map a 422 `loc` to the control that produced that field (or null). */
  function controlForLoc(loc) {
    const p = loc[0] === 'body' ? loc.slice(1) : loc.slice();
    switch (p[0]) {
      case 'asymmetry': return 'asymmetry';
      case 'f_min_hz': return 'fMin';
      case 'f_max_hz': return 'fMax';
      case 'n_points': case 'frequencies_hz': return 'nPoints';
      case 'outputs': return 'outputs';
      case 'f_mesh_hz': return 'thF';
      case 'system': break;
      default: return null;
    }
    const q = p.slice(1);
    switch (q[0]) {
      case 'helix_angle_deg': return 'helix';
      case 'damping_ratio': return 'zeta';
      case 'gears':
        if (q[2] === 'torque_nm') return 'torque';
        if (q[2] === 'support_stiffness_n_per_m') return DIRS.includes(q[3]) ? 'dir-' + q[3] : 'supportScale';
        return null;
      case 'meshes':
        if (q[2] === 'mean_stiffness_n_per_m') return 'km';
        if (q[2] === 'stiffness_amplitude_n_per_m') return 'kaRatio';
        if (q[2] === 'te_amplitude_m') return 'te';
        return null;
      default: return null;
    }
  }
  const locText = (loc) =>
    loc.filter((x) => x !== 'body').map((x, i) => (typeof x === 'number' ? `[${x}]` : (i ? '.' : '') + x)).join('');

  function setErrors(source, items) {
    if (!items.length && !state.errors.has(source)) return; // no change
    if (items.length) state.errors.set(source, items);
    else state.errors.delete(source);
    renderErrors();
  }
  function apiErrorItems(err) {
    if (err.items.length) {
      return err.items.map((d) => {
        const loc = Array.isArray(d.loc) ? d.loc : [];
        const key = controlForLoc(loc);
        return { key: key || 'system', msg: key ? d.msg : `${locText(loc) || 'input'}: ${d.msg}` };
      });
    }
    return [{ key: 'system', msg: err.message }];
  }

  function renderErrors() {
    const byKey = new Map();
    const local = state.errors.get('local') || [];
    const localKeys = new Set(local.map((e) => e.key));
    for (const [source, items] of state.errors) {
      for (const { key, msg } of items) {
        if (source !== 'local' && localKeys.has(key)) continue;
        if (!byKey.has(key)) byKey.set(key, []);
        if (!byKey.get(key).includes(msg)) byKey.get(key).push(msg);
      }
    }
    for (const [key, id] of Object.entries(CONTROL_IDS)) {
      const msgs = byKey.get(key) || [];
      const box = document.getElementById(id + '-error');
      if (box) box.textContent = msgs.join(' · ');
      for (const input of [document.getElementById(id), document.getElementById(id + '-num')]) {
        if (!input) continue;
        if (msgs.length) input.setAttribute('aria-invalid', 'true');
        else input.removeAttribute('aria-invalid');
      }
      if (msgs.length && key.startsWith('dir-')) $('#bearing-details').open = true;
    }
    const banner = $('#system-error');
    const sysMsgs = byKey.get('system') || [];
    banner.textContent = sysMsgs.join(' · ');
    banner.hidden = sysMsgs.length === 0;
    const sweepBad = state.errors.has('sweep') || [...localKeys].some((k) => k !== 'thF');
    const timeBad = state.errors.has('th') || [...localKeys].some((k) => !['fMin', 'fMax', 'nPoints', 'outputs'].includes(k));
    $('#panel-sweep').classList.toggle('stale', sweepBad && !!state.sweep);
    $('#panel-df').classList.toggle('stale', sweepBad && !!state.sweep);
    $('#sweep-stale').hidden = !(sweepBad && state.sweep);
    $('#panel-time').classList.toggle('stale', timeBad && !!state.history);
    setStatus();
  }

  // ------------------------------------------------------------------ status line
  let lastTiming = '';
  function setStatus() {
    const dot = $('#status-dot');
    const text = $('#status-text');
    const busy = hook.inFlight() > 0;
    const bad = [...state.errors.keys()].some((k) => k !== 'upload');
    const cls = 'dot ' + (busy ? 'busy' : bad ? 'err' : 'ok');
    if (dot.className !== cls) dot.className = cls;
    const msg = busy ? 'computing…' + (lastTiming ? ' · ' + lastTiming : '') : bad ? 'input error · see the highlighted field' : lastTiming || 'ready';
    if (text.textContent !== msg) text.textContent = msg;
  }

  // ------------------------------------------------------------------ live channels
  /** At most one request in flight; inputs meanwhile coalesce into one follow-up (latest wins). */
  class Channel {
    constructor(name, make, onResult, onError) {
      this.name = name;
      this.make = make; // () => {run(signal)} | null
      this.onResult = onResult; // (result, meta) => Promise
      this.onError = onError || ((err) => console.warn(`helidyn: ${name}:`, err)); // eslint-disable-line no-console
      this.seq = 0;
      this.shownSeq = 0;
      this.busy = false;
      this.dirty = false;
      this.firstInputAt = null;
      this.lastInputAt = null;
      this.ctrl = null;
      this.after = null; // another channel to let go first (it draws what the user is looking at)
      this.waiting = false;
    }
    idle() {
      return !this.busy && !this.dirty && !this.kicked && !this.waiting;
    }
    trigger(inputAt) {
      if (inputAt != null) {
        if (this.firstInputAt == null) this.firstInputAt = inputAt;
        this.lastInputAt = inputAt;
      }
      this.dirty = true;
      if (!this.busy && !this.kicked && !this.waiting) {
        this.kicked = true;
        queueMicrotask(() => { this.kicked = false; this.pump(); }); // right after this event's handlers
      }
    }
    /** Drop what is in flight (a new system was loaded) and start over. */
    reset() {
      if (this.ctrl) this.ctrl.abort();
      this.shownSeq = this.seq; // whatever is still on its way is stale
      this.trigger(null);
    }
    async pump() {
      if (this.busy || this.waiting || !this.dirty) return;
      if (this.after && !this.after.idle()) {
        this.waiting = true;
        const t0 = performance.now();
        while (!this.after.idle() && performance.now() - t0 < 300) await sleep(8);
        this.waiting = false;
      }
      this.dirty = false;
      const firstAt = this.firstInputAt;
      const lastAt = this.lastInputAt;
      this.firstInputAt = this.lastInputAt = null;
      const job = this.make();
      if (!job) return;
      const seq = ++this.seq;
      const ctrl = (this.ctrl = new AbortController());
      this.busy = true;
      setStatus();
      try {
        const sentAt = performance.now();
        const result = await job.run(ctrl.signal);
        const answeredAt = performance.now();
        if (seq > this.shownSeq) {
          this.shownSeq = seq;
          // stale: newer inputs are waiting, so an error in this answer is about values already replaced
          await this.onResult(result, { seq, firstAt, lastAt, job, sentAt, answeredAt, stale: this.dirty });
        }
      } catch (err) {
        if (!isAbort(err) && seq > this.shownSeq && !this.dirty) this.onError(err);
      } finally {
        this.busy = false;
        if (this.ctrl === ctrl) this.ctrl = null;
        setStatus();
        if (this.dirty) this.pump();
      }
    }
  }

  const settle = (promise) => promise.then((value) => ({ ok: true, value }), (error) => ({ ok: false, error }));

  /** Handle an analysis failure: 4xx go next to their controls, the rest to the status line. */
  function reportFailure(source, err) {
    if (isAbort(err)) return true;
    if (err instanceof ApiError && err.status >= 400 && err.status < 500) {
      setErrors(source, apiErrorItems(err));
    } else if (err instanceof ApiError) {
      lastTiming = `${source}: ${err.message}`;
      setStatus();
    } else {
      lastTiming = 'server unreachable';
      setStatus();
    }
    return true;
  }

  const sweepChannel = new Channel(
    'sweep',
    () => {
      const cfg = state.sweepCfg;
      if (![cfg.fMin, cfg.fMax].every(Number.isFinite)) return null;
      const system = currentSystem(false);
      if (!system) return null;
      const body = sweepRequest(system, twoInputs() ? state.params.asymmetry : null, cfg, state.outputs.slice());
      const modesKey = JSON.stringify(body.system);
      return {
        body,
        modesKey,
        run: async (signal) => {
          const t0 = performance.now();
          const info = { cached: false, prefetched: false };
          const modes = state.modesKey === modesKey && state.modes ? Promise.resolve(state.modes) : api('/api/modes', { system: body.system }, signal);
          const [sweep, modal] = await Promise.all([settle(cachedSweep(body, signal, info)), settle(modes)]);
          return { sweep, modal, ms: performance.now() - t0, cached: info.cached, prefetched: info.prefetched };
        },
      };
    },
    async (result, meta) => {
      const { sweep, modal } = result;
      if (modal.ok) {
        setErrors('modes', []);
        if (state.modes !== modal.value) {
          state.modes = modal.value;
          state.modesKey = meta.job.modesKey;
          renderModeTable();
        }
      } else if (!meta.stale && sweep.ok) {
        reportFailure('modes', modal.error); // (when both fail, the sweep reports the same input error)
      }
      if (!sweep.ok) {
        if (!meta.stale) reportFailure('sweep', sweep.error);
        return;
      }
      setErrors('sweep', []);
      state.sweep = sweep.value;
      state.sweepBody = meta.job.body;
      await plotlyReady;
      const r0 = performance.now();
      await renderSweep();
      const r1 = performance.now();
      await nextPaint();
      const now = performance.now();
      hook.renderCount += 1;
      hook.lastSweep = state.sweep;
      hook.lastSweepRequest = state.sweepBody;
      hook.renderLog.push({ seq: meta.seq, asymmetry: state.sweepBody.asymmetry ?? null });
      if (hook.renderLog.length > 200) hook.renderLog.shift();
      if (meta.lastAt != null) {
        hook.lastRenderMs = now - meta.lastAt;
        hook.lastRenderFromFirstMs = now - meta.firstAt;
        hook.latencies.push(hook.lastRenderMs);
        hook.lastPhases = {
          queue: meta.sentAt - meta.lastAt, api: meta.answeredAt - meta.sentAt, wait: r0 - meta.answeredAt,
          draw: r1 - r0, paint: now - r1, cached: result.cached, prefetched: result.prefetched,
        };
        if (hook.latencies.length > 500) hook.latencies.shift();
      }
      const server = result.cached ? 'cached' : `${Math.round(result.ms)} ms API`;
      lastTiming = `${state.sweep.frequency_hz.length} pts · ${server} · ${Math.round(now - r0)} ms draw`;
      renderErrors();
      if (state.eMarkerDirty) {
        state.eMarkerDirty = false;
        if (onScreen.get('panel-peak') !== false) moveEMarker();
        else if (!deferredDraws.has('panel-peak')) deferredDraws.set('panel-peak', renderPeak);
      }
      await drawWhenVisible('panel-df', renderDynamicFactor);
      drawWhenVisible('panel-peaks', async () => renderSummary());
      if (!meta.stale) schedulePrefetch();
      if (state.peakAfterSweep) {
        state.peakAfterSweep = false;
        schedulePeak(50);
      }
    },
  );

  const historyCache = { key: null, value: null };
  const timeChannel = new Channel(
    'time history',
    () => {
      const f = state.th.f;
      if (!Number.isFinite(f)) return null;
      const output = state.th.output;
      const body = analysis({ f_mesh_hz: f, periods: 2, samples_per_period: 128, outputs: [output] });
      if (!body) return null;
      const two = 'asymmetry' in body;
      const e = two ? body.asymmetry : null;
      const zeroKey = JSON.stringify([body.system, f, output]);
      return {
        body,
        run: async (signal) => {
          const current = api('/api/time-history', body, signal);
          let zero = null;
          if (two && e !== 0) {
            zero = historyCache.key === zeroKey ? Promise.resolve(historyCache.value) : api('/api/time-history', { ...body, asymmetry: 0 }, signal);
          }
          const [cur, z] = await Promise.all([current, zero]);
          if (two) {
            historyCache.key = zeroKey;
            historyCache.value = e === 0 ? cur : z;
          }
          return { current: cur, zero: e === 0 ? cur : z, e, output, two };
        },
      };
    },
    async (result) => {
      setErrors('th', []);
      state.history = result;
      await drawWhenVisible('panel-time', renderTimeHistory);
    },
    (err) => reportFailure('th', err),
  );
  timeChannel.after = sweepChannel;
  const channels = [sweepChannel, timeChannel];

  // ------------------------------------------------------------------ peak RMS vs e (batch)
  const peakJob = { timer: 0, ctrl: null, seq: 0, busy: false };
  function schedulePeak(delay = 400) {
    clearTimeout(peakJob.timer);
    peakJob.timer = setTimeout(runPeak, delay);
  }

  function largestMaxima(y, count) {
    const idx = [];
    for (let i = 0; i < y.length; i++) {
      const left = i === 0 ? -Infinity : y[i - 1];
      const right = i === y.length - 1 ? -Infinity : y[i + 1];
      if (y[i] >= left && y[i] >= right) idx.push(i);
    }
    return idx.sort((a, b) => y[b] - y[a]).slice(0, count);
  }

  async function runPeak() {
    if (peakJob.ctrl) peakJob.ctrl.abort(); // an older study is dropped
    peakJob.ctrl = null;
    peakJob.busy = false;
    const seq = ++peakJob.seq;
    const cfg = state.sweepCfg;
    const system = currentSystem(false);
    const sub = $('#peak-sub');
    if (!twoInputs()) {
      state.peak = null;
      sub.textContent = 'needs a stage with exactly two input gears';
      await plotlyReady;
      Plotly.purge('peak-plot');
      $('#peak-plot').innerHTML = '<p class="panel-msg">The torque asymmetry e applies to stages with exactly two input gears.</p>';
      return;
    }
    if (!system || ![cfg.fMin, cfg.fMax].every(Number.isFinite)) return;
    const ctrl = (peakJob.ctrl = new AbortController());
    const outputs = state.outputs.slice();
    const n = Math.min(cfg.n, PEAK_COARSE_MAX);
    const fTh = Number.isFinite(state.th.f) && state.th.f > 0 ? state.th.f : null;
    peakJob.busy = true;
    setStatus();
    await plotlyReady;
    sub.textContent = `computing ${E_GRID.length} sweeps…`;
    const one = async (e) => {
      const coarse = await cachedSweep(sweepRequest(system, e, { ...cfg, n }, outputs), ctrl.signal);
      const f = coarse.frequency_hz;
      const fine = new Set(fTh != null ? [fTh] : []);
      for (const dof of outputs) {
        for (const i of largestMaxima(coarse.rms_m[dof], 3)) {
          const lo = f[Math.max(i - 1, 0)];
          const hi = f[Math.min(i + 1, f.length - 1)];
          for (let k = 0; k < PEAK_REFINE; k++) fine.add(lo + ((hi - lo) * k) / (PEAK_REFINE - 1));
        }
      }
      const freqs = [...fine].sort((a, b) => a - b);
      const refined = await api('/api/sweep', { system, asymmetry: e, frequencies_hz: freqs, outputs }, ctrl.signal);
      const out = {};
      for (const dof of outputs) {
        let best = { rms: -1, f: NaN };
        for (const s of [coarse, refined]) {
          s.rms_m[dof].forEach((v, i) => { if (v > best.rms) best = { rms: v, f: s.frequency_hz[i] }; });
        }
        const at = fTh != null ? refined.rms_m[dof][refined.frequency_hz.indexOf(fTh)] : null;
        out[dof] = { ...best, at };
      }
      return out;
    };
    try {
      const results = new Array(E_GRID.length);
      let next = 0;
      const worker = async () => {
        while (next < E_GRID.length) {
          const i = next++;
          results[i] = await one(E_GRID[i]);
        }
      };
      await Promise.all([worker(), worker()]); // two at a time: the server has two workers
      if (seq !== peakJob.seq) return;
      state.peak = { outputs, results, fTh, n, fMin: cfg.fMin, fMax: cfg.fMax };
      await drawWhenVisible('panel-peak', renderPeak);
    } catch (err) {
      if (seq === peakJob.seq && !isAbort(err)) sub.textContent = 'not computed: ' + err.message;
    } finally {
      if (seq === peakJob.seq) {
        peakJob.busy = false;
        setStatus();
      }
    }
  }

  // ------------------------------------------------------------------ plots
  const AXIS = {
    gridcolor: '#edf1f6', zeroline: false, exponentformat: 'power', showline: true, linecolor: '#cfd7e2', ticks: 'outside',
    tickcolor: '#cfd7e2', ticklen: 4, automargin: true, title: { standoff: 8 },
  };
  function layoutBase(extra) {
    return {
      margin: { l: 62, r: 14, t: 30, b: 44 },
      paper_bgcolor: '#ffffff',
      plot_bgcolor: '#ffffff',
      font: { family: FONT_FAMILY, size: 11.5, color: '#344054' },
      hovermode: 'x unified',
      hoverlabel: { bgcolor: '#ffffff', bordercolor: '#cfd7e2', font: { family: FONT_FAMILY, size: 11.5, color: '#101828' } },
      legend: { orientation: 'h', x: 0, xanchor: 'left', y: 1.02, yanchor: 'bottom', font: { size: 11.5 }, bgcolor: 'rgba(0,0,0,0)' },
      ...extra,
    };
  }
  const plotConfig = (filename) => ({
    responsive: true,
    displaylogo: false,
    modeBarButtonsToRemove: ['select2d', 'lasso2d'],
    toImageButtonOptions: { format: 'png', filename, scale: 2 },
  });

  function colorOf(dof) {
    if (!state.colors.has(dof)) {
      const used = new Set(state.colors.values());
      state.colors.set(dof, PALETTE.find((c) => !used.has(c)) || PALETTE[state.colors.size % PALETTE.length]);
    }
    return state.colors.get(dof);
  }

  /** Non-rigid modes within [lo, hi], grouped when frequencies coincide. */
  function modeGroups(lo, hi) {
    if (!state.modes) return [];
    const groups = [];
    for (const m of state.modes.modes) {
      if (m.kind === 'rigid' || m.frequency_hz < lo || m.frequency_hz > hi) continue;
      const last = groups[groups.length - 1];
      if (last && Math.abs(m.frequency_hz - last.f) <= 1e-6 * m.frequency_hz) last.modes.push(m);
      else groups.push({ f: m.frequency_hz, modes: [m] });
    }
    return groups;
  }
  function modeMarkers(lo, hi, faint) {
    const shapes = [];
    for (const g of modeGroups(lo, hi)) {
      const mesh = g.modes.some((m) => m.kind === 'mesh');
      const types = [...new Set(g.modes.map((m) => m.symmetry))];
      const color = TYPE_COLOR[types.length === 1 ? types[0] : null];
      const selected = g.modes.some((m) => m.index === state.selectedMode);
      const shape = {
        type: 'line', xref: 'x', yref: 'paper', x0: g.f, x1: g.f, y0: 0, y1: 1, layer: 'below',
        line: { color, width: selected ? 2.4 : 1, dash: mesh ? 'dash' : 'dot' },
        opacity: faint ? 0.3 : selected ? 1 : mesh ? 0.75 : 0.45,
      };
      if (!faint && (mesh || selected)) {
        const label = selected ? `${g.modes.map((m) => m.index + 1).join(',')} · ${g.f.toFixed(1)} Hz` : '';
        shape.label = { text: label || types.map((t) => t || '·').join(''), textposition: 'end', textangle: 0, yanchor: 'bottom', padding: 2, font: { size: selected ? 11 : 9.5, color } };
      }
      shapes.push(shape);
    }
    return { shapes };
  }

  function sweepLayout() {
    const cfg = state.sweepCfg;
    const s = state.sweep;
    const body = state.sweepBody;
    const lo = Math.min(...s.frequency_hz);
    const hi = Math.max(...s.frequency_hz);
    const { shapes } = modeMarkers(lo, hi, false);
    const yaxis = { ...AXIS, title: { text: 'RMS displacement (µm)', standoff: 8 }, type: cfg.yLog ? 'log' : 'linear', exponentformat: 'power' };
    if (cfg.yLog) {
      const peak = Math.max(...body.outputs.map((d) => Math.max(...s.rms_m[d])), nonlinearPeak());
      if (peak > 0) yaxis.range = [Math.log10(peak * UM) - 6, Math.log10(peak * UM) + 0.3];
      yaxis.dtick = 1; // decades only
    } else {
      yaxis.rangemode = 'tozero';
    }
    // Fixed margins (no automargin): the plot redraws on every slider step, and automargin costs a
    // second layout pass whenever the tick labels change width.
    yaxis.automargin = false;
    return layoutBase({
      xaxis: { ...AXIS, automargin: false, title: { text: 'Mesh frequency (Hz)', standoff: 6 }, range: [lo, hi], hoverformat: '.1f' },
      yaxis,
      shapes,
      legend: { orientation: 'v', x: 1.01, xanchor: 'left', y: 1, yanchor: 'top', font: { size: 11.5 }, bgcolor: 'rgba(0,0,0,0)', itemwidth: 24 },
      margin: { l: 70, r: 10, t: 26, b: 48 },
      uirevision: `${cfg.fMin}|${cfg.fMax}|${cfg.yLog}`,
    });
  }

  async function renderSweep() {
    await plotlyReady;
    const s = state.sweep;
    const body = state.sweepBody;
    const overall = Math.max(...body.outputs.map((d) => Math.max(...s.rms_m[d])));
    const traces = body.outputs.map((dof) => {
      const y = s.rms_m[dof].map((v) => v * UM);
      const peak = Math.max(...s.rms_m[dof]);
      const zero = !(peak > 1e-12 * overall);
      return {
        type: 'scatter', mode: 'lines', name: zero ? `${dof} ≡ 0 (round-off)` : dof,
        x: s.frequency_hz, y, line: { color: colorOf(dof), width: 1.8 },
        hovertemplate: `${dof} %{y:.4~g} µm<extra></extra>`,
      };
    });
    const branches = nonlinearTraces(); // the backlash sweep's up/down branches: none while it is off
    if (branches.length) {
      body.outputs.forEach((dof, i) => Object.assign(traces[i], { name: traces[i].name.replace(dof, `${dof} linear`), opacity: 0.4 }));
      traces.push(...branches);
    }
    await Plotly.react('sweep-plot', traces, sweepLayout(), plotConfig('helidyn-rms-sweep'));
    const e = 'asymmetry' in body ? `e = ${sig(body.asymmetry, 3)}` : 'no asymmetry (not a two-input stage)';
    $('#sweep-sub').textContent = `${e} · ${s.frequency_hz.length} points, ${sig(body.f_min_hz)}–${sig(body.f_max_hz)} Hz · harmonic balance · click a frequency for the time history`;
  }

  async function renderDynamicFactor() {
    await plotlyReady;
    const s = state.sweep;
    const meshes = Object.keys(s.dynamic_factor);
    const meshColors = ['#0f766e', '#e8590c', '#7c3aed', '#c2255c', '#1098ad', '#2f9e44'];
    const traces = meshes.map((name, i) => ({
      type: 'scatter', mode: 'lines', name: `mesh ${name}`, x: s.frequency_hz, y: s.dynamic_factor[name],
      line: { color: meshColors[i % meshColors.length], width: 1.7 }, connectgaps: false,
      hovertemplate: `mesh ${name} %{y:.4f}<extra></extra>`,
    }));
    const lo = s.frequency_hz[0];
    const hi = s.frequency_hz[s.frequency_hz.length - 1];
    const { shapes } = modeMarkers(lo, hi, true);
    shapes.push({ type: 'line', xref: 'paper', x0: 0, x1: 1, yref: 'y', y0: 1, y1: 1, line: { color: '#667085', width: 1, dash: 'dot' } });
    await Plotly.react('df-plot', traces, layoutBase({
      xaxis: { ...AXIS, title: { text: 'Mesh frequency (Hz)', standoff: 6 }, range: [lo, hi], hoverformat: '.1f' },
      yaxis: { ...AXIS, title: { text: 'Dynamic factor (–)', standoff: 8 } },
      legend: { ...layoutBase({}).legend, x: 1, xanchor: 'right' },
      shapes,
      uirevision: `${state.sweepCfg.fMin}|${state.sweepCfg.fMax}`,
    }), plotConfig('helidyn-dynamic-factor'));
    hook.renders.df += 1;
  }

  async function renderTimeHistory() {
    await plotlyReady;
    const h = state.history;
    const out = h.output;
    const traces = [];
    const series = [];
    if (h.two && h.e !== 0 && h.zero) series.push({ label: 'e = 0', data: h.zero, color: '#98a2b3', dash: 'dash' });
    series.push({ label: h.two ? `e = ${sig(h.e, 3)}` : 'current', data: h.current, color: colorOf(out), dash: 'solid' });
    let meanText = '';
    // the physical scale of the problem: the mesh deflections (static + dynamic), m
    const scale = Math.max(...series.flatMap((s) => Object.values(s.data.mesh_deflection_m).map((v) => Math.max(...v.map(Math.abs)))));
    let bigOnes = 0;
    for (const s of series) {
      const x = s.data.t_s.map((t) => t * 1e3);
      const raw = s.data.displacement_m[out];
      const mean = raw.reduce((a, b) => a + b, 0) / raw.length;
      const y = raw.map((v) => (v - mean) * UM);
      const rms = Math.sqrt(y.reduce((a, b) => a + b * b, 0) / y.length);
      traces.push({
        type: 'scatter', mode: 'lines', name: `${s.label} · RMS ${rms > 1e-9 * scale * UM ? sig(rms, 3) + ' µm' : '0 (round-off)'}`, x, y,
        line: { color: s.color, width: 1.8, dash: s.dash, shape: 'spline', smoothing: 0.6 },
        hovertemplate: `${s.label} %{y:.4~g} µm<extra></extra>`,
      });
      if (rms > 1e-9 * scale * UM) bigOnes += 1;
      meanText = Math.abs(mean) > 1e-9 * scale ? `mean ${sig(mean * UM, 3)} µm removed` : 'mean 0';
    }
    const yaxis = { ...AXIS, title: { text: `${out} about its mean (µm)`, standoff: 8 } };
    if (!bigOnes) yaxis.range = [-1e-3, 1e-3]; // all at round-off: show them as the zero they are
    await Plotly.react('time-plot', traces, layoutBase({
      xaxis: { ...AXIS, title: { text: 'Time (ms)', standoff: 6 }, hoverformat: '.4f' },
      yaxis,
      showlegend: true,
    }), plotConfig('helidyn-time-history'));
    $('#time-sub').textContent = `${out} at ${sig(h.current.f_mesh_hz, 5)} Hz · 2 mesh periods · ${meanText}`;
    hook.renders.time += 1;
  }

  async function renderPeak() {
    const pk = state.peak;
    if (!pk) return;
    await plotlyReady;
    const note = $('#peak-plot .panel-msg'); // left by a stage without two inputs
    if (note) note.remove();
    const dof = pk.outputs.includes(state.peakOutput) ? state.peakOutput : pk.outputs[0];
    const rows = pk.results.map((r) => r[dof]);
    const traces = [{
      type: 'scatter', mode: 'lines+markers', name: `peak ${dof}`, x: E_GRID, y: rows.map((r) => r.rms * UM),
      customdata: rows.map((r) => r.f), line: { color: colorOf(dof), width: 2 }, marker: { size: 6 },
      hovertemplate: `peak %{y:.4~g} µm at %{customdata:.1f} Hz<extra></extra>`,
    }];
    if (pk.fTh != null) {
      traces.push({
        type: 'scatter', mode: 'lines+markers', name: `at ${sig(pk.fTh, 5)} Hz`, x: E_GRID, y: rows.map((r) => r.at * UM),
        line: { color: '#667085', width: 1.5, dash: 'dash' }, marker: { size: 5, symbol: 'square' },
        hovertemplate: `at ${sig(pk.fTh, 5)} Hz %{y:.4~g} µm<extra></extra>`,
      });
    }
    await Plotly.react('peak-plot', traces, layoutBase({
      xaxis: { ...AXIS, title: { text: 'Torque asymmetry e (–)', standoff: 6 }, range: [-0.01, 0.51], hoverformat: '.2f' },
      yaxis: { ...AXIS, title: { text: `${dof} RMS (µm)`, standoff: 8 }, rangemode: 'tozero' },
      shapes: [currentEShape()],
    }), plotConfig('helidyn-peak-vs-e'));
    $('#peak-sub').textContent = `max over ${sig(pk.fMin)}–${sig(pk.fMax)} Hz, refined at the 3 largest peaks · dotted: current e`;
    hook.renders.peak += 1;
  }
  function currentEShape() {
    return { type: 'line', xref: 'x', yref: 'paper', x0: state.params.asymmetry, x1: state.params.asymmetry, y0: 0, y1: 1, line: { color: '#0f766e', width: 1.2, dash: 'dot' } };
  }
  function moveEMarker() {
    const div = $('#peak-plot');
    if (state.peak && div.data && Number.isFinite(state.params.asymmetry)) Plotly.relayout(div, { shapes: [currentEShape()] });
  }

  // ------------------------------------------------------------------ mode table
  function renderModeTable() {
    const tbody = $('#mode-table tbody');
    const m = state.modes;
    const rows = m.modes.map((mode) => {
      const energy = Object.values(mode.mesh_energy_fraction).reduce((a, b) => a + b, 0);
      const cls = mode.symmetry ? mode.symmetry.toLowerCase() : 'n';
      const sel = mode.index === state.selectedMode;
      return `<tr data-index="${mode.index}" class="${mode.kind}" aria-selected="${sel}" tabindex="-1">
        <td class="num">${mode.index + 1}</td>
        <td class="num">${fixed(mode.frequency_hz, 1)}</td>
        <td><span class="badge ${cls}" title="${mode.symmetry ? 'Type ' + mode.symmetry : 'no 180° symmetry class'}">${mode.symmetry || '–'}</span></td>
        <td>${mode.kind}</td>
        <td class="num energy" style="--share:${(clamp(energy, 0, 1) * 100).toFixed(1)}%">${fixed(energy * 100, 1)}</td>
        <td class="dofs">${mode.dominant_dofs.map(esc).join(' ')}</td></tr>`;
    });
    tbody.innerHTML = rows.join('');
    const focusRow = tbody.querySelector('tr[aria-selected="true"]') || tbody.querySelector('tr');
    if (focusRow) focusRow.tabIndex = 0;
    $('#modes-sub').textContent = `${m.modes.length} modes · ${m.dof_names.length} DOF · mean mesh stiffness · choose a row to view it`;
    hook.renders.modes += 1;
  }

  function selectMode(index, focus) {
    markMode(index, focus);
    sendViewer({ view: 'mode', mode_index: index });
  }
  function markMode(index, focus) {
    const tbody = $('#mode-table tbody');
    state.selectedMode = index;
    for (const tr of tbody.rows) {
      const on = Number(tr.dataset.index) === index;
      tr.setAttribute('aria-selected', String(on));
      tr.tabIndex = on ? 0 : -1;
      if (on && focus) tr.focus();
    }
    const mode = state.modes && state.modes.modes.find((m) => m.index === index);
    if (mode) {
      $('#viewer-sub').textContent = `mode ${index + 1} · ${mode.frequency_hz.toFixed(1)} Hz · Type ${mode.symmetry || '–'} · ${mode.kind}`;
    }
    if (state.sweep && $('#sweep-plot').data) {
      const lo = state.sweep.frequency_hz[0];
      const hi = state.sweep.frequency_hz[state.sweep.frequency_hz.length - 1];
      Plotly.relayout('sweep-plot', modeMarkers(lo, hi, false));
    }
  }

  // ------------------------------------------------------------------ summary
  function renderSummary() {
    const s = state.sweep;
    const body = state.sweepBody;
    const f = s.frequency_hz;
    const overall = Math.max(...body.outputs.map((d) => Math.max(...s.rms_m[d])));
    const argmax = (arr) => arr.reduce((best, v, i) => (v != null && (best < 0 || v > arr[best]) ? i : best), -1);
    let html = '<table><thead><tr><th>Output</th><th class="num">max RMS (µm)</th><th class="num">at (Hz)</th></tr></thead><tbody>';
    for (const dof of body.outputs) {
      const y = s.rms_m[dof];
      const i = argmax(y);
      const zero = !(y[i] > 1e-12 * overall);
      html += `<tr><td><span class="swatch" style="background:${colorOf(dof)}"></span>${esc(dof)}</td>` +
        (zero ? '<td class="num zero">0 (round-off)</td><td class="num zero">–</td>' : `<td class="num">${sig(y[i] * UM, 4)}</td><td class="num">${fixed(f[i], 1)}</td>`) + '</tr>';
    }
    html += '</tbody></table><table><thead><tr><th>Mesh</th><th class="num">static force (kN)</th><th class="num">max DF</th><th class="num">at (Hz)</th></tr></thead><tbody>';
    for (const mesh of Object.keys(s.dynamic_factor)) {
      const y = s.dynamic_factor[mesh];
      const i = argmax(y);
      html += `<tr><td>${esc(mesh)}</td><td class="num">${sig(s.static_mesh_force_n[mesh] / 1e3, 4)}</td>` +
        `<td class="num">${i >= 0 ? fixed(y[i], 3) : '–'}</td><td class="num">${i >= 0 ? fixed(f[i], 1) : '–'}</td></tr>`;
    }
    html += '</tbody></table>';
    $('#summary').innerHTML = html;
  }

  // ------------------------------------------------------------------ viewer
  async function probeViewer() {
    const panel = $('#viewer-panel');
    let ok = false;
    if (new URLSearchParams(location.search).get('viewer') !== 'off') {
      try {
        const res = await fetch('/viewer/', { cache: 'no-store' });
        ok = res.ok;
      } catch (_) {
        ok = false;
      }
    }
    state.viewer.available = ok;
    hook.viewer = ok;
    panel.hidden = !ok;
    document.body.classList.toggle('no-viewer', !ok);
    if (ok) $('#viewer-frame').src = '/viewer/';
  }

  /** Tell the viewer what to show (ignored when the viewer is not there: 404). */
  function sendViewer(view) {
    state.viewer.view = view;
    clearTimeout(state.viewer.timer);
    state.viewer.timer = setTimeout(async () => {
      const system = currentSystem(false);
      if (!system) return;
      if (state.viewer.ctrl) state.viewer.ctrl.abort();
      const ctrl = (state.viewer.ctrl = new AbortController());
      const body = { system, asymmetry: twoInputs() ? state.params.asymmetry : null, ...view };
      try {
        await api('/api/viewer/state', body, ctrl.signal);
      } catch (_) {
        // 404: no viewer yet; anything else is the viewer's business
      }
    }, 0);
  }
  /** After a change of the system, show the viewer the same state again (debounced). */
  let viewerResync = 0;
  function resyncViewer() {
    if (!state.viewer.view) return;
    clearTimeout(viewerResync);
    viewerResync = setTimeout(() => sendViewer(state.viewer.view), 300);
  }

  // ------------------------------------------------------------------ controls
  const sliderPos = (s, v) => (s.log ? Math.round((LOG_STEPS * Math.log(clamp(v, s.min, s.max) / s.min)) / Math.log(s.max / s.min)) : clamp(v, s.min, s.max));
  const sliderVal = (s, pos) => (s.log ? Number((s.min * Math.pow(s.max / s.min, pos / LOG_STEPS)).toPrecision(3)) : Number(pos));

  function buildControls() {
    for (const s of SLIDERS) {
      const field = el('div', { class: 'field', id: s.id + '-field' });
      field.innerHTML = `
        <div class="field-head"><label for="${s.id}">${esc(s.label)} <span class="sym">${s.sym}</span></label>
        <span class="unit"${s.unit === '–' ? ' title="dimensionless"' : ''}>${s.unit === '–' ? '(–)' : esc(s.unit)}</span></div>
        <div class="slider-row">
          <input type="range" id="${s.id}" min="${s.log ? 0 : s.min}" max="${s.log ? LOG_STEPS : s.max}" step="${s.log ? 1 : s.step}"
            aria-describedby="${s.id}-error" aria-valuetext="">
          <input type="number" id="${s.id}-num" step="${s.log ? s.numStep : s.step}" aria-label="${esc(s.label)}${s.unit === '–' ? '' : ' in ' + esc(s.unit)}"
            aria-describedby="${s.id}-error" inputmode="decimal">
        </div>
        <div class="field-error" id="${s.id}-error" role="alert"></div>`;
      $('#group-' + s.group).append(field);
      const range = field.querySelector('input[type=range]');
      const num = field.querySelector('input[type=number]');
      range.addEventListener('input', (ev) => {
        const v = sliderVal(s, range.value);
        lastSlider = s;
        state.params[s.key] = v;
        num.value = inputText(v);
        range.setAttribute('aria-valuetext', `${inputText(v)} ${s.unit === '–' ? '' : s.unit}`.trim());
        clearLocal(s.key);
        changed(s.key, ev);
      });
      num.addEventListener('input', (ev) => {
        const text = num.value.trim();
        const v = text === '' ? NaN : Number(text);
        if (!Number.isFinite(v)) {
          state.params[s.key] = NaN;
          setLocal(s.key, 'enter a number');
          return;
        }
        state.params[s.key] = v;
        range.value = sliderPos(s, v);
        clearLocal(s.key);
        changed(s.key, ev);
      });
    }
    // per-direction bearing stiffness
    const grid = $('#group-dirs');
    for (const d of DIRS) {
      const f = el('div', { class: 'field' });
      f.innerHTML = `<label for="bearing-${d}">${d}</label>
        <input type="number" id="bearing-${d}" step="10" min="0" aria-label="bearing stiffness ${d} in N/µm" aria-describedby="bearing-${d}-error">
        <span class="eff" id="bearing-${d}-eff"></span>`;
      grid.append(f);
      const input = f.querySelector('input');
      input.addEventListener('input', (ev) => {
        const text = input.value.trim();
        const v = text === '' ? NaN : Number(text);
        state.dirs[d] = v;
        if (!Number.isFinite(v)) return setLocal('dir-' + d, `${d}: enter a number`);
        clearLocal('dir-' + d);
        changed('dir-' + d, ev);
      });
    }
    const errs = el('div', { class: 'dir-errors' });
    for (const d of DIRS) errs.append(el('div', { class: 'field-error', id: `bearing-${d}-error`, role: 'alert' }));
    grid.append(errs);

    // sweep settings
    const numberSetting = (id, key, apply) => {
      const input = document.getElementById(id);
      input.addEventListener('input', (ev) => {
        const text = input.value.trim();
        const v = text === '' ? NaN : Number(text);
        apply(v);
        if (!Number.isFinite(v)) return setLocal(key, 'enter a number');
        clearLocal(key);
        changed(key, ev);
      });
    };
    numberSetting('f-min', 'fMin', (v) => { state.sweepCfg.fMin = v; });
    numberSetting('f-max', 'fMax', (v) => { state.sweepCfg.fMax = v; });
    numberSetting('th-frequency', 'thF', (v) => { state.th.f = v; });
    $('#n-points').addEventListener('change', (ev) => {
      state.sweepCfg.n = Number($('#n-points').value);
      changed('nPoints', ev);
    });
    for (const r of document.querySelectorAll('input[name="y-scale"]')) {
      r.addEventListener('change', () => {
        state.sweepCfg.yLog = $('#y-log').checked;
        if (state.sweep) renderSweep();
      });
    }
    $('#th-output').addEventListener('change', (ev) => {
      state.th.output = $('#th-output').value;
      changed('thOutput', ev);
    });
    $('#peak-output').addEventListener('change', () => {
      state.peakOutput = $('#peak-output').value;
      renderPeak();
    });
  }

  function setLocal(key, msg) {
    const items = (state.errors.get('local') || []).filter((e) => e.key !== key);
    items.push({ key, msg });
    setErrors('local', items);
  }
  function clearLocal(key) {
    const before = state.errors.get('local') || [];
    if (!before.some((e) => e.key === key)) return; // nothing to clear: no DOM work on the input path
    setErrors('local', before.filter((e) => e.key !== key));
  }

  /** Put the parameter values into the controls (after a system was loaded). */
  function syncControls() {
    for (const s of SLIDERS) {
      const v = state.params[s.key];
      const range = document.getElementById(s.id);
      range.value = sliderPos(s, v);
      range.setAttribute('aria-valuetext', `${inputText(v)} ${s.unit === '–' ? '' : s.unit}`.trim());
      document.getElementById(s.id + '-num').value = inputText(v);
    }
    for (const d of DIRS) document.getElementById('bearing-' + d).value = inputText(state.dirs[d]);
    const two = twoInputs();
    for (const id of ['asymmetry', 'asymmetry-num']) document.getElementById(id).disabled = !two;
    renderOutputs();
    renderDerived();
  }

  function renderDerived() {
    const p = state.params;
    const note = $('#torques-note');
    const inputs = state.base ? inputGears(state.base) : [];
    const lines = [];
    if (inputs.length === 2 && Number.isFinite(p.torque) && Number.isFinite(p.asymmetry)) {
      lines.push(`<span title="the second input carries (1 − e) × the first's torque">T<sub>${esc(inputs[0])}</sub> = ${sig(p.torque, 5)} N·m, T<sub>${esc(inputs[1])}</sub> = ${sig((1 - p.asymmetry) * p.torque, 5)} N·m</span>`);
    } else if (inputs.length !== 2) {
      lines.push(`${inputs.length} input gears (${inputs.map(esc).join(', ')}), each at T; e applies to two-input stages only`);
    }
    for (const n of state.adoptNotes || []) lines.push(`<span class="note">${esc(n)}</span>`);
    const html = lines.join('<br>');
    if (note.innerHTML !== html) note.innerHTML = html;
    for (const d of DIRS) {
      const eff = state.dirs[d] * p.supportScale;
      const text = Number.isFinite(eff) ? `→ ${sig(eff, 4)}` : '';
      const box = document.getElementById(`bearing-${d}-eff`);
      if (box.textContent !== text) box.textContent = text;
    }
  }

  function renderOutputs() {
    const box = $('#outputs');
    box.innerHTML = '';
    for (const g of state.base.gears) {
      box.append(el('span', { class: 'gear', title: `gear ${g.name}` }, esc(g.name)));
      for (const c of COORDS) {
        const dof = c + g.name;
        const on = state.outputs.includes(dof);
        const chip = el('button', { type: 'button', class: 'chip', 'aria-pressed': String(on), title: `RMS of ${dof}`, 'data-dof': dof }, esc(c));
        if (on) chip.style.background = colorOf(dof);
        chip.addEventListener('click', (ev) => {
          const i = state.outputs.indexOf(dof);
          if (i >= 0) {
            if (state.outputs.length === 1) return; // keep one output
            state.outputs.splice(i, 1);
          } else {
            state.outputs.push(dof);
          }
          renderOutputs();
          changed('outputs', ev);
        });
        box.append(chip);
      }
    }
    const dofs = dofNames(state.base);
    fillSelect($('#th-output'), dofs, state.th.output, (v) => { state.th.output = v; });
    fillSelect($('#peak-output'), state.outputs, state.peakOutput, (v) => { state.peakOutput = v; });
  }
  function fillSelect(select, values, current, set) {
    const value = values.includes(current) ? current : values[0];
    select.innerHTML = values.map((v) => `<option${v === value ? ' selected' : ''}>${esc(v)}</option>`).join('');
    set(value);
  }

  /** A control changed: decide what to recompute. */
  function changed(key, ev) {
    const at = ev && ev.timeStamp > 0 && ev.timeStamp <= performance.now() ? ev.timeStamp : performance.now();
    hook.lastInputAt = at;
    renderDerived();
    const system = !['asymmetry', 'fMin', 'fMax', 'nPoints', 'outputs', 'thF', 'thOutput'].includes(key);
    if (!['thF', 'thOutput'].includes(key)) sweepChannel.trigger(at);
    if (!['fMin', 'fMax', 'nPoints', 'outputs'].includes(key)) timeChannel.trigger(at);
    if (key === 'asymmetry') state.eMarkerDirty = true; // moved after the sweep is drawn
    else if (key !== 'thOutput') schedulePeak();
    if (system || key === 'asymmetry') resyncViewer();
    analysesChanged();
    nonlinearChanged();
  }

  // ------------------------------------------------------------------ loading systems
  async function loadSystem(system, label) {
    adoptSystem(system, label);
    const dofs = dofNames(state.base);
    state.outputs = state.outputs.filter((d) => dofs.includes(d));
    if (!state.outputs.length) state.outputs = DEFAULT_OUTPUTS.every((d) => dofs.includes(d)) ? DEFAULT_OUTPUTS.slice() : dofs.slice(0, 6);
    if (!dofs.includes(state.th.output)) state.th.output = dofs.includes('wy2') ? 'wy2' : dofs[0];
    state.selectedMode = null;
    state.modes = null;
    state.modesKey = null;
    state.errors.delete('local');
    state.errors.delete('sweep');
    state.errors.delete('modes');
    state.errors.delete('th');
    syncControls();
    renderErrors();
    for (const c of channels) c.reset();
    state.peakAfterSweep = true; // the study starts once the first sweep is drawn
    resyncViewer();
    analysesLoaded();
    nonlinearLoaded();
  }

  async function choosePreset(name) {
    try {
      const system = await api('/api/presets/' + encodeURIComponent(name));
      setErrors('upload', []);
      await loadSystem(system, name);
    } catch (err) {
      setErrors('upload', [{ key: 'system', msg: `preset ${name}: ${err.message}` }]);
    }
  }

  async function uploadFile(file) {
    let system;
    try {
      system = JSON.parse(await file.text());
    } catch (err) {
      setErrors('upload', [{ key: 'system', msg: `${file.name}: not JSON (${err.message})` }]);
      return;
    }
    try {
      await api('/api/system/check', { system });
    } catch (err) {
      const items = err instanceof ApiError && err.items.length
        ? err.items.map((d) => ({ key: 'system', msg: `${file.name}: ${locText(d.loc || []) || 'system'}: ${d.msg}` }))
        : [{ key: 'system', msg: `${file.name}: ${err.message}` }];
      setErrors('upload', items);
      return;
    }
    setErrors('upload', []);
    const select = $('#preset');
    let opt = select.querySelector('option[data-file]');
    if (!opt) {
      opt = el('option', { 'data-file': '1', value: '__file__' });
      select.append(opt);
    }
    opt.textContent = `file: ${file.name}`;
    select.value = '__file__';
    await loadSystem(system, file.name);
  }

  // ------------------------------------------------------------------ exports
  function sweepCsv(answer, body) {
    const meshes = Object.keys(answer.dynamic_factor);
    const header = ['frequency_hz', ...body.outputs.map((d) => `rms_${d}_m`), ...meshes.map((m) => `dynamic_factor_${m}`),
      ...meshes.map((m) => `dte_rms_${m}_m`), ...meshes.map((m) => `mesh_force_rms_${m}_n`)];
    const columns = [answer.frequency_hz, ...body.outputs.map((d) => answer.rms_m[d]), ...meshes.map((m) => answer.dynamic_factor[m]),
      ...meshes.map((m) => answer.dte_rms_m[m]), ...meshes.map((m) => answer.mesh_force_rms_n[m])];
    const lines = [header.join(',')];
    for (let i = 0; i < answer.frequency_hz.length; i++) {
      lines.push(columns.map((c) => (c[i] == null ? '' : String(c[i]))).join(','));
    }
    return lines.join('\n') + '\n';
  }
  const exportName = (ext) => {
    const body = state.sweepBody;
    const e = body && 'asymmetry' in body ? `-e${body.asymmetry}` : '';
    return `helidyn-sweep-${(state.base.name || 'stage').replace(/[^A-Za-z0-9_-]+/g, '_')}${e}.${ext}`;
  };

  // ------------------------------------------------------------------ analyses: stability map, Campbell, study
  // Requests of their own, outside the live channels: the stability map and the study run when their
  // Compute button is pressed, the Campbell diagram a moment after the stage changes (only while it is
  // on screen).  Each keeps at most one request (a newer one aborts the older: latest wins) and its last
  // answer; when the request the controls describe now differs from the one answered, the panel is
  // greyed with a note.
  const STABILITY_CELLS_MAX = 40000; // the server's max_stability_cells; the grid choices stay below it (80 × 400)
  const STABILITY_DECADES = 2; // colour scale below ρ = 1: log10 ρ over 2 decades (ρ ≤ 0.01 at its end)
  const STUDY_PEAK_POINTS = 500; // sweep points per value of a peaks study (at most the sweep's own)
  const CAMPBELL_POINTS = 200;
  const CAMPBELL_DEBOUNCE_MS = 300;
  const CURRENT_COLOR = '#0f766e';

  /** Study parameters (the names of helidyn's parameter vocabulary); values shown in `unit`, sent × `si`. */
  const STUDY_PARAMS = [
    { name: 'helix_angle_deg', key: 'helix', label: 'Helix angle β', axis: 'Helix angle β (°)', unit: '°', from: 0, to: 45, n: 19, log: false },
    { name: 'support_scale', key: 'supportScale', label: 'Bearing stiffness scale', axis: 'Bearing stiffness scale (×)', unit: '×', from: 0.1, to: 10, n: 21, log: true },
    { name: 'mean_stiffness_n_per_m', key: 'km', label: 'Mean mesh stiffness km', axis: 'Mean mesh stiffness k<sub>m</sub> (N/µm)', unit: 'N/µm', si: N_PER_UM, from: 50, to: 1000, n: 21, log: true },
    { name: 'ka_over_km', key: 'kaRatio', label: 'Stiffness variation ka/km', axis: 'k<sub>a</sub>/k<sub>m</sub> (–)', unit: '–', from: 0, to: 0.5, n: 21, log: false },
    { name: 'damping_ratio', key: 'zeta', label: 'Damping ratio ζ', axis: 'Damping ratio ζ (–)', unit: '–', from: 0.005, to: 0.1, n: 21, log: true },
    { name: 'asymmetry', key: 'asymmetry', label: 'Torque asymmetry e', axis: 'Torque asymmetry e (–)', unit: '–', from: 0, to: 0.5, n: 11, log: false, twoInputs: true },
  ];
  const studyParam = (name) => STUDY_PARAMS.find((p) => p.name === name) || STUDY_PARAMS[0];

  const newJob = (path) => ({ path, ctrl: null, seq: 0, busy: false, key: null, body: null, answer: null, sentKey: null, errors: [], errorKind: null, failedKey: null, timer: 0, ms: 0 });
  const jobs = { stability: newJob('/api/stability'), campbell: newJob('/api/campbell'), study: newJob('/api/study') };
  /** The panel's controls (element ids); their errors go to `${id}-error`. */
  const PANEL_CONTROLS = {
    stability: ['stab-ka-max', 'stab-rows', 'stab-f-min', 'stab-f-max', 'stab-points'],
    campbell: ['cb-speed-min', 'cb-speed-max', 'cb-orders'],
    study: ['study-param', 'study-from', 'study-to', 'study-count'],
  };
  const studyState = { memory: {} }; // per parameter: the range last entered

  Object.assign(hook.renders, { stability: 0, campbell: 0, study: 0 });
  Object.assign(hook, {
    lastStability: null, lastStabilityRequest: null,
    lastCampbell: null, lastCampbellRequest: null,
    lastStudy: null, lastStudyRequest: null,
  });
  const liveInFlight = hook.inFlight;
  hook.inFlight = () => liveInFlight() + Object.values(jobs).filter((j) => j.busy).length;

  const numberIn = (id) => {
    const text = document.getElementById(id).value.trim();
    return text === '' ? NaN : Number(text);
  };
  const round12 = (v) => Number(v.toPrecision(12));
  const systemKey = (body) => JSON.stringify([body.system, body.asymmetry ?? null]);

  /** The current system with one control back at the loaded file's value (the analysis sets it itself). */
  function analysisWithout(key, extra) {
    if (!state.base) return null;
    const saved = state.params[key];
    state.params[key] = state.initial[key];
    try {
      return analysis(extra);
    } finally {
      state.params[key] = saved;
    }
  }

  // ---- request bodies: {body} or {local: [{id, msg}]} (a field that is not a number: nothing is sent)
  function stabilityBody() {
    const sweep = $('#stab-f-sweep').checked;
    const kaMax = numberIn('stab-ka-max');
    const rows = Number($('#stab-rows').value);
    const n = Number($('#stab-points').value);
    const fMin = sweep ? state.sweepCfg.fMin : numberIn('stab-f-min');
    const fMax = sweep ? state.sweepCfg.fMax : numberIn('stab-f-max');
    const local = [];
    if (!Number.isFinite(kaMax)) local.push({ id: 'stab-ka-max', msg: 'enter a number' });
    if (!sweep && !Number.isFinite(fMin)) local.push({ id: 'stab-f-min', msg: 'enter a number' });
    if (!sweep && !Number.isFinite(fMax)) local.push({ id: 'stab-f-max', msg: 'enter a number' });
    if (local.length) return { local };
    if (!Number.isFinite(fMin) || !Number.isFinite(fMax)) return { local: [], elsewhere: true };
    const ka = Array.from({ length: rows }, (_, i) => round12((kaMax * (i + 1)) / rows));
    // ka = ratio × km replaces the meshes' amplitudes: the k_a/k_m control does not enter the map
    const body = analysisWithout('kaRatio', { f_min_hz: fMin, f_max_hz: fMax, n_points: n, ka_ratios: ka });
    return body ? { body } : { local: [], elsewhere: true };
  }

  function campbellBody() {
    const lo = numberIn('cb-speed-min');
    const hi = numberIn('cb-speed-max');
    const local = [];
    if (!Number.isFinite(lo)) local.push({ id: 'cb-speed-min', msg: 'enter a number' });
    if (!Number.isFinite(hi)) local.push({ id: 'cb-speed-max', msg: 'enter a number' });
    if (local.length) return { local };
    const k = Number($('#cb-orders').value);
    const body = analysis({ speed_min_rpm: lo, speed_max_rpm: hi, orders: Array.from({ length: k }, (_, i) => i + 1), n_points: CAMPBELL_POINTS });
    return body ? { body } : { local: [], elsewhere: true };
  }

  function studyValues() {
    const from = numberIn('study-from');
    const to = numberIn('study-to');
    const count = numberIn('study-count');
    const log = $('#study-log').checked;
    const local = [];
    if (!Number.isFinite(from)) local.push({ id: 'study-from', msg: 'enter a number' });
    if (!Number.isFinite(to)) local.push({ id: 'study-to', msg: 'enter a number' });
    if (!Number.isInteger(count) || count < 1) local.push({ id: 'study-count', msg: 'enter a whole number ≥ 1' });
    if (!local.length && log && !(from > 0 && to > 0)) local.push({ id: from > 0 ? 'study-to' : 'study-from', msg: 'log spacing needs values > 0' });
    if (local.length) return { local };
    const values = Array.from({ length: count }, (_, i) => {
      const t = count === 1 ? 0 : i / (count - 1);
      return round12(log ? from * Math.pow(to / from, t) : from + (to - from) * t);
    });
    return { values, log };
  }

  function studyBody() {
    const p = studyParam($('#study-param').value);
    const grid = studyValues();
    if (grid.local) return grid;
    const peaks = $('#study-peaks').checked;
    const extra = { parameter: p.name, values: grid.values.map((v) => (p.si ? round12(v * p.si) : v)), analyses: peaks ? ['modes', 'peaks'] : ['modes'] };
    if (peaks) {
      const cfg = state.sweepCfg;
      if (![cfg.fMin, cfg.fMax].every(Number.isFinite)) return { local: [], elsewhere: true };
      Object.assign(extra, { f_min_hz: cfg.fMin, f_max_hz: cfg.fMax, n_points: Math.min(cfg.n, STUDY_PEAK_POINTS), outputs: state.outputs.slice() });
    }
    // the study sets the parameter itself: its own control stays out of the request
    const body = analysisWithout(p.key, extra);
    return body ? { body, param: p, log: grid.log } : { local: [], elsewhere: true };
  }
  const BODIES = { stability: stabilityBody, campbell: campbellBody, study: studyBody };

  // ---- errors: beside the panel's control that `loc` names, else in the panel (and beside a
  // parameter control in the sidebar when `loc` names one)
  function panelControlFor(name, loc, item, body) {
    const p = loc[0] === 'body' ? loc.slice(1) : loc.slice();
    if (p.length !== 1) return null;
    const field = p[0];
    if (name === 'stability') {
      return { ka_ratios: 'stab-ka-max', f_min_hz: 'stab-f-min', f_max_hz: 'stab-f-max', n_points: 'stab-points', frequencies_hz: 'stab-points' }[field] || null;
    }
    if (name === 'campbell') return { speed_min_rpm: 'cb-speed-min', speed_max_rpm: 'cb-speed-max', orders: 'cb-orders' }[field] || null;
    if (field === 'parameter') return 'study-param';
    if (field === 'n_points') return 'study-count'; // values × sweep points: fewer values
    if (field === 'values') {
      if (/^too_(long|short)$/.test(item.type || '')) return 'study-count';
      // values are checked in order: the first is the "from" value, any later one lies towards "to"
      return body && body.values.length > 1 && item.input !== body.values[0] ? 'study-to' : 'study-from';
    }
    return null;
  }

  function apiItemsFor(name, err, body) {
    if (!(err instanceof ApiError) || !err.items.length) return [{ msg: err.message, text: err.message }];
    return err.items.map((d) => {
      const loc = Array.isArray(d.loc) ? d.loc : [];
      const id = panelControlFor(name, loc, d, body);
      if (id) return { id, msg: d.msg };
      const key = controlForLoc(loc);
      return { key, msg: d.msg, text: `${locText(loc) || 'input'}: ${d.msg}` };
    });
  }

  /** kind: 'local' (not a number), 'api' (a 4xx answer to `failedKey`), 'server' (5xx, unreachable). */
  function setPanelErrors(name, items, kind, failedKey) {
    const job = jobs[name];
    if (!items.length && !job.errors.length) return;
    job.errors = items;
    job.errorKind = items.length ? kind : null;
    job.failedKey = failedKey ?? null;
    const byId = new Map();
    const loose = [];
    for (const it of items) {
      if (it.id) byId.set(it.id, [...(byId.get(it.id) || []), it.msg]);
      else loose.push(it.text || it.msg);
    }
    for (const id of PANEL_CONTROLS[name]) {
      const msgs = byId.get(id) || [];
      const box = document.getElementById(id + '-error');
      box.textContent = msgs.join(' · ');
      box.title = box.textContent;
      const input = document.getElementById(id);
      if (msgs.length) input.setAttribute('aria-invalid', 'true');
      else input.removeAttribute('aria-invalid');
    }
    const msg = document.getElementById(name + '-msg');
    msg.innerHTML = loose.map((t) => `<div>${esc(t)}</div>`).join('');
    msg.hidden = loose.length === 0;
    // sidebar controls that `loc` names show it too; any input error shows in the status line
    setErrors(name, kind === 'server' ? [] : items.map((it) => ({ key: it.key || 'panel-' + name, msg: it.msg })));
    refreshStale(name);
  }

  function refreshStale(name) {
    const job = jobs[name];
    const made = BODIES[name]();
    const key = made.body ? JSON.stringify(made.body) : null;
    let note = '';
    if (job.answer) {
      if (job.errorKind === 'local' || job.errorKind === 'api' || !made.body) note = 'Showing the last valid result: correct the highlighted input.';
      else if (name !== 'campbell' && key !== job.key) {
        note = systemKey(made.body) === systemKey(job.body)
          ? 'The settings changed after this was computed: press Compute.'
          : 'The stage changed after this was computed: press Compute.';
      }
    }
    const panel = document.getElementById('panel-' + name);
    if (panel.classList.contains('stale') !== !!note) panel.classList.toggle('stale', !!note);
    const box = document.getElementById(name + '-stale');
    if (box.textContent !== note) box.textContent = note;
    box.hidden = !note;
    return { made, key };
  }

  /** Controls or the stage changed: re-check local input, drop errors about values since replaced, restyle. */
  function refreshPanel(name) {
    const job = jobs[name];
    const made = BODIES[name]();
    if (made.local && made.local.length) {
      setPanelErrors(name, made.local, 'local');
    } else if (job.errorKind === 'local' ||
      ((job.errorKind === 'api' || job.errorKind === 'server') && (!made.body || JSON.stringify(made.body) !== job.failedKey))) {
      setPanelErrors(name, [], null);
    }
    refreshStale(name);
    if (name === 'stability') {
      const rows = Number($('#stab-rows').value);
      const n = Number($('#stab-points').value);
      if (!job.busy) $('#stability-cells').textContent = `${rows} × ${n} = ${rows * n} cells`;
    }
  }

  // ---- running
  const DRAWS = {};
  async function runAnalysis(name) {
    const job = jobs[name];
    const made = BODIES[name]();
    if (!made.body) {
      if (made.local && made.local.length) setPanelErrors(name, made.local, 'local');
      else setPanelErrors(name, [{ msg: 'correct the highlighted input first', text: 'Correct the highlighted input first.' }], 'local');
      return;
    }
    if (job.ctrl) job.ctrl.abort(); // latest wins
    const ctrl = (job.ctrl = new AbortController());
    const seq = ++job.seq;
    const key = JSON.stringify(made.body);
    job.sentKey = key;
    job.busy = true;
    busyLook(name, true, made.body);
    setStatus();
    const t0 = performance.now();
    try {
      const answer = await api(job.path, made.body, ctrl.signal);
      if (seq !== job.seq) return;
      Object.assign(job, { answer, body: made.body, key, ms: performance.now() - t0, param: made.param || null, log: !!made.log });
      setPanelErrors(name, [], null);
      await plotlyReady;
      await drawWhenVisible('panel-' + name, DRAWS[name]);
    } catch (err) {
      if (seq !== job.seq || isAbort(err)) return;
      if (err instanceof ApiError && err.status >= 400 && err.status < 500) setPanelErrors(name, apiItemsFor(name, err, made.body), 'api', key);
      else setPanelErrors(name, [{ msg: err.message, text: err instanceof ApiError ? `server: ${err.message}` : 'server unreachable' }], 'server', key);
    } finally {
      if (seq === job.seq) {
        job.busy = false;
        job.ctrl = null;
        busyLook(name, false);
        setStatus();
        refreshPanel(name);
      }
    }
  }

  function busyLook(name, busy, body) {
    const panel = document.getElementById('panel-' + name);
    panel.setAttribute('aria-busy', String(busy));
    const button = document.getElementById(name + '-compute');
    if (button) button.textContent = busy ? 'Computing…' : 'Compute';
    if (name === 'stability' && busy) $('#stability-cells').textContent = `computing ${body.ka_ratios.length * body.n_points} cells…`;
  }

  /** Campbell: a moment after the last change, when on screen and the live sweep has gone first. */
  function scheduleCampbell(delay = CAMPBELL_DEBOUNCE_MS) {
    const job = jobs.campbell;
    clearTimeout(job.timer);
    job.timer = setTimeout(() => drawWhenVisible('panel-campbell', campbellIfChanged), delay);
  }
  async function campbellIfChanged() {
    const made = campbellBody();
    if (made.body && JSON.stringify(made.body) === jobs.campbell.sentKey) return; // asked already (answered or failed)
    for (let i = 0; i < 50 && !sweepChannel.idle(); i++) await sleep(10);
    await runAnalysis('campbell');
  }

  let analysesTimer = 0;
  /** Called by changed(): anything may have moved. */
  function analysesChanged() {
    clearTimeout(analysesTimer);
    analysesTimer = setTimeout(() => {
      syncStabilityRange();
      for (const name of Object.keys(jobs)) refreshPanel(name);
      moveCurrentMarkers();
    }, 120);
    scheduleCampbell();
  }

  /** Called by loadSystem(): a new stage drops what is in flight for the old one. */
  function analysesLoaded() {
    for (const [name, job] of Object.entries(jobs)) {
      if (job.ctrl) job.ctrl.abort();
      job.seq += 1;
      job.ctrl = null;
      job.busy = false;
      job.sentKey = null;
      busyLook(name, false);
      setPanelErrors(name, [], null);
    }
    fillStudyParams();
    analysesChanged();
  }

  function syncStabilityRange() {
    if (!$('#stab-f-sweep').checked) return;
    for (const [id, v] of [['stab-f-min', state.sweepCfg.fMin], ['stab-f-max', state.sweepCfg.fMax]]) {
      const text = inputText(v);
      const input = document.getElementById(id);
      if (input.value !== text) input.value = text;
    }
  }

  // ---- the stability map
  /** Colour coordinate of ρ: log10 ρ scaled to [-1, 0] below ρ = 1 (over 2 decades) and to [0, 1] above (up to the largest ρ). */
  const stabilityTop = (rhoMax) => Math.max(Math.log10(Math.max(rhoMax, 1)), Math.log10(1.01));
  function stabilityZ(rho, top) {
    const l = Math.log10(rho);
    return l <= 0 ? Math.max(l / STABILITY_DECADES, -1) : Math.min(l / top, 1);
  }
  const STABILITY_COLORS = [
    [0, '#173a6a'], [0.2, '#2f5f9c'], [0.36, '#6f9bd0'], [0.46, '#c3d6ec'], [0.5, '#f4f6f9'],
    [0.5, '#fde2c4'], [0.62, '#f8a864'], [0.78, '#e8590c'], [0.9, '#b42318'], [1, '#7a1408'],
  ];

  /** Tongues of the answer grouped by origin: onset (lowest ka/km), frequency span and largest ρ. */
  function tongueGroups(answer) {
    const groups = new Map();
    for (const t of answer.tongues) {
      const g = groups.get(t.origin);
      if (!g) {
        groups.set(t.origin, { origin: t.origin, at: t.origin_frequency_hz, onset: t.ka_over_km, onsetF: 0.5 * (t.f_low_hz + t.f_high_hz), lo: t.f_low_hz, hi: t.f_high_hz, rho: t.max_spectral_radius, top: t.ka_over_km, topF: 0.5 * (t.f_low_hz + t.f_high_hz) });
        continue;
      }
      if (t.ka_over_km < g.onset) Object.assign(g, { onset: t.ka_over_km, onsetF: 0.5 * (t.f_low_hz + t.f_high_hz) });
      if (t.ka_over_km >= g.top) Object.assign(g, { top: t.ka_over_km, topF: 0.5 * (t.f_low_hz + t.f_high_hz) });
      g.lo = Math.min(g.lo, t.f_low_hz);
      g.hi = Math.max(g.hi, t.f_high_hz);
      g.rho = Math.max(g.rho, t.max_spectral_radius);
    }
    return [...groups.values()].sort((a, b) => a.onset - b.onset || b.rho - a.rho);
  }
  const originHtml = (label) => esc(label).replace(/f(\d+)/g, 'f<sub>$1</sub>');

  function kaMarker() {
    const v = state.params.kaRatio;
    if (!Number.isFinite(v)) return [];
    return [{
      type: 'line', xref: 'paper', x0: 0, x1: 1, yref: 'y', y0: v, y1: v, line: { color: CURRENT_COLOR, width: 1.6, dash: 'dash' },
      label: { text: `current k<sub>a</sub>/k<sub>m</sub> = ${sig(v, 3)}`, textposition: 'end', yanchor: 'bottom', padding: 3, font: { size: 11, color: CURRENT_COLOR } },
    }];
  }

  async function renderStability() {
    await plotlyReady;
    const job = jobs.stability;
    const s = job.answer;
    const div = $('#stability-plot');
    const note = div.querySelector('.panel-msg');
    if (note) note.remove();
    const rhoMax = Math.max(...s.spectral_radius.map((row) => Math.max(...row)));
    const top = stabilityTop(rhoMax);
    const z = s.spectral_radius.map((row) => row.map((r) => stabilityZ(r, top)));
    const ticks = [[0.01, '≤ 0.01'], [0.1, '0.1'], [0.5, '0.5'], [1, '1']];
    const above = [1.002, 1.005, 1.01, 1.02, 1.05, 1.1, 1.2, 1.5, 2, 3, 5, 10].filter((r) => Math.log10(r) >= 0.2 * top && Math.log10(r) <= top * 1.0001);
    const picks = above.length <= 3 ? above : [above[0], above[Math.floor(above.length / 2)], above[above.length - 1]];
    for (const r of picks) ticks.push([r, String(r)]);
    const ka = s.ka_over_km;
    const step = ka.length > 1 ? ka[1] - ka[0] : ka[0];
    const traces = [
      {
        type: 'heatmap', x: s.frequency_hz, y: ka, z, customdata: s.spectral_radius, zmin: -1, zmax: 1, colorscale: STABILITY_COLORS,
        hovertemplate: 'f<sub>mesh</sub> %{x:.1f} Hz · k<sub>a</sub>/k<sub>m</sub> %{y:.4~f}<br>ρ = %{customdata:.4f}<extra></extra>',
        colorbar: {
          title: { text: 'ρ', side: 'top' }, tickvals: ticks.map(([r]) => stabilityZ(r, top)), ticktext: ticks.map(([, t]) => t),
          thickness: 12, len: 1, outlinewidth: 0, ticks: 'outside', ticklen: 3, x: 1.01, xpad: 4,
        },
      },
      {
        type: 'contour', x: s.frequency_hz, y: ka, z, autocontour: false, contours: { start: 0, end: 0, size: 1, coloring: 'none' },
        line: { color: '#101828', width: 1.5 }, showscale: false, hoverinfo: 'skip', name: 'ρ = 1',
      },
    ];
    const groups = tongueGroups(s);
    const annotations = groups.slice(0, 8).map((g, i) => ({
      x: g.onsetF, y: g.onset, xref: 'x', yref: 'y', text: originHtml(g.origin), showarrow: true, arrowhead: 0, arrowwidth: 1,
      arrowcolor: '#475467', ax: 0, ay: i % 2 ? 34 : 22, font: { size: 11, color: '#101828' }, bgcolor: 'rgba(255,255,255,0.85)', borderpad: 1,
    }));
    const lo = s.frequency_hz[0];
    const hi = s.frequency_hz[s.frequency_hz.length - 1];
    await Plotly.react('stability-plot', traces, layoutBase({
      hovermode: 'closest',
      xaxis: { ...AXIS, title: { text: 'Mesh frequency (Hz)', standoff: 6 }, range: [lo, hi], showgrid: false },
      yaxis: { ...AXIS, title: { text: 'k<sub>a</sub>/k<sub>m</sub> (–)', standoff: 8 }, range: [Math.max(0, ka[0] - step / 2), ka[ka.length - 1] + step / 2], showgrid: false },
      margin: { l: 62, r: 10, t: 30, b: 44 },
      shapes: kaMarker(),
      annotations,
      showlegend: false,
    }), plotConfig('helidyn-stability-map'));
    renderTongues(groups, rhoMax);
    const b = job.body;
    $('#stability-sub').innerHTML = `${ka.length} × ${s.frequency_hz.length} cells · ${sig(b.f_min_hz)}–${sig(b.f_max_hz)} Hz · k<sub>a</sub>/k<sub>m</sub> ${sig(ka[0], 3)}–${sig(ka[ka.length - 1], 3)} · largest ρ = ${fixed(rhoMax, 4)} · black line: ρ = 1 · dashed: current k<sub>a</sub>/k<sub>m</sub> · ${Math.round(job.ms)} ms`;
    hook.lastStability = s;
    hook.lastStabilityRequest = b;
    hook.renders.stability += 1;
  }

  function renderTongues(groups, rhoMax) {
    const tbody = $('#stability-tongues tbody');
    const current = state.params.kaRatio;
    if (!groups.length) {
      tbody.innerHTML = `<tr><td colspan="5" class="empty">No unstable cell on this grid (largest ρ = ${fixed(rhoMax, 4)}).</td></tr>`;
      return;
    }
    tbody.innerHTML = groups.map((g) => {
      const reached = Number.isFinite(current) && g.onset <= current + 1e-12;
      return `<tr class="${reached ? 'reached' : ''}"${reached ? ' title="unstable at the current ka/km"' : ''}>
        <td class="origin">${originHtml(g.origin)}</td><td class="num">${fixed(g.at, 1)}</td><td class="num">${sig(g.onset, 4)}</td>
        <td class="num">${fixed(g.lo, 0)}–${fixed(g.hi, 0)}</td><td class="num">${fixed(g.rho, 4)}</td></tr>`;
    }).join('');
  }

  // ---- the Campbell diagram
  const orderText = (c) => (c.source === 'mesh' ? `mesh ${c.order}×` : `${c.source} ${c.order}×`);

  async function renderCampbell() {
    await plotlyReady;
    const job = jobs.campbell;
    const c = job.answer;
    const div = $('#campbell-plot');
    const note = div.querySelector('.panel-msg');
    if (note) note.remove();
    const speed = c.speed_rpm;
    const lo = speed[0];
    const hi = speed[speed.length - 1];
    const fn = c.natural_frequencies_hz;
    const fTop = Math.max(...fn) * 1.08;
    const xs = Array.from({ length: 11 }, (_, i) => lo + ((hi - lo) * i) / 10);
    const traces = [];
    for (const cls of ['A', 'B', null]) {
      for (const kind of ['mesh', 'bearing']) {
        const idx = fn.map((_, i) => i).filter((i) => c.symmetry[i] === cls && c.kind[i] === kind);
        if (!idx.length) continue;
        const group = cls ? `Type ${cls}` : 'unclassified';
        traces.push({
          type: 'scatter', mode: 'lines', name: `${group} modes`, showlegend: false, // the panel header has their legend
          x: idx.flatMap(() => [...xs, null]), y: idx.flatMap((i) => [...xs.map(() => fn[i]), null]),
          customdata: idx.flatMap((i) => [...xs.map(() => i + 1), null]),
          line: { color: TYPE_COLOR[cls], width: kind === 'mesh' ? 1.5 : 1, dash: kind === 'mesh' ? 'dash' : 'dot' },
          opacity: kind === 'mesh' ? 0.8 : 0.55,
          hovertemplate: `mode %{customdata} · %{y:.1f} Hz · ${group}, ${kind}<extra></extra>`,
        });
      }
    }
    const annotations = [];
    const lineEnd = (f) => {
      const f0 = f[0];
      const f1 = f[f.length - 1];
      return f1 <= fTop ? { x: hi, y: f1, xanchor: 'right', yanchor: 'bottom' } : { x: lo + ((hi - lo) * (fTop - f0)) / (f1 - f0), y: fTop, xanchor: 'right', yanchor: 'top' };
    };
    Object.entries(c.mesh_order_hz).forEach(([k, f], i) => {
      traces.push({
        type: 'scatter', mode: 'lines', name: 'mesh orders k·N·n/60', legendgroup: 'orders', showlegend: i === 0,
        x: speed, y: f, line: { color: '#1f2937', width: 1.6 }, hovertemplate: `mesh ${k}× · %{x:.0f} rpm → %{y:.1f} Hz<extra></extra>`,
      });
      if (f[0] < fTop) annotations.push({ ...lineEnd(f), text: `${k}×`, showarrow: false, font: { size: 11, color: '#1f2937' }, xshift: -2 });
    });
    const shafts = Object.entries(c.shaft_order_hz);
    shafts.forEach(([gear, f], i) => {
      traces.push({
        type: 'scatter', mode: 'lines', name: 'shaft orders', legendgroup: 'shaft', showlegend: i === 0,
        x: speed, y: f, line: { color: '#98a2b3', width: 1 }, hovertemplate: `shaft ${esc(gear)} · %{y:.1f} Hz<extra></extra>`,
      });
    });
    // crossings, marker area by the mesh force the mode carries there (open: none, or round-off)
    const fMax = Math.max(0, ...c.crossings.map((x) => x.excitation_n));
    const excited = (x) => x.excitation_n > 1e-9 * fMax;
    for (const cls of ['A', 'B', null]) {
      const rows = c.crossings.map((x, rank) => ({ ...x, rank })).filter((x) => x.symmetry === cls);
      if (!rows.length) continue;
      traces.push({
        type: 'scatter', mode: 'markers', name: `crossing, ${cls ? 'Type ' + cls : 'unclassified'}`, legendgroup: 'crossings', showlegend: false,
        x: rows.map((x) => x.speed_rpm), y: rows.map((x) => x.frequency_hz),
        customdata: rows.map((x) => [x.rank + 1, x.mode_index + 1, orderText(x), excited(x) ? sig(x.excitation_n, 4) : '0']),
        marker: {
          color: TYPE_COLOR[cls], size: rows.map((x) => (fMax > 0 ? 6 + 12 * Math.sqrt(x.excitation_n / fMax) : 7)),
          symbol: rows.map((x) => (excited(x) ? 'circle' : 'circle-open')), line: { color: '#ffffff', width: 0.8 },
        },
        hovertemplate: '#%{customdata[0]} · mode %{customdata[1]} × %{customdata[2]}<br>%{x:.0f} rpm · %{y:.1f} Hz · %{customdata[3]} N<extra></extra>',
      });
    }
    await Plotly.react('campbell-plot', traces, layoutBase({
      hovermode: 'closest',
      xaxis: { ...AXIS, title: { text: 'Input speed (rpm)', standoff: 6 }, range: [lo, hi] },
      yaxis: { ...AXIS, title: { text: 'Frequency (Hz)', standoff: 8 }, range: [0, fTop] },
      annotations,
      uirevision: `${lo}|${hi}`,
    }), plotConfig('helidyn-campbell'));
    renderCrossings(c, fMax);
    const pinion = gearOf(job.body.system, inputGears(job.body.system)[0]);
    const n = pinion && pinion.teeth ? ` (N = ${pinion.teeth})` : '';
    $('#campbell-sub').textContent = `${sig(lo, 5)}–${sig(hi, 5)} rpm of the first input gear · mesh orders k·N·n/60${n} · ${c.crossings.length} crossings · marker size: mesh force`;
    hook.lastCampbell = c;
    hook.lastCampbellRequest = job.body;
    hook.renders.campbell += 1;
  }

  /** Forces below 1e-9 of the largest are round-off (a symmetric stage does not excite Type A modes). */
  function renderCrossings(c, fMax) {
    const tbody = $('#campbell-table tbody');
    if (!c.crossings.length) {
      tbody.innerHTML = '<tr><td colspan="9" class="empty">No order line meets a natural frequency in this speed range.</td></tr>';
      return;
    }
    tbody.innerHTML = c.crossings.map((x, i) => {
      const cls = x.symmetry ? x.symmetry.toLowerCase() : 'n';
      const excited = x.excitation_n > 1e-9 * fMax;
      const force = excited ? sig(x.excitation_n, 4) : x.excitation_n > 0 ? '0 (round-off)' : '0';
      return `<tr class="${excited ? '' : 'quiet'}"><td class="num">${i + 1}</td><td class="num">${fixed(x.speed_rpm, 1)}</td><td class="num">${fixed(x.frequency_hz, 1)}</td>
        <td>${esc(orderText(x))}</td><td class="num">${x.mode_index + 1}</td>
        <td><span class="badge ${cls}">${x.symmetry || '–'}</span></td><td>${esc(x.kind)}</td>
        <td class="num">${fixed(x.mesh_energy_fraction * 100, 1)}</td><td class="num">${force}</td></tr>`;
    }).join('');
  }

  // ---- the parameter study
  function studyMarker(p) {
    const v = p && state.params[p.key];
    if (!Number.isFinite(v)) return [];
    return [{ type: 'line', xref: 'x', yref: 'paper', x0: v, x1: v, y0: 0, y1: 1, line: { color: CURRENT_COLOR, width: 1.4, dash: 'dot' } }];
  }

  async function renderStudy() {
    await plotlyReady;
    const job = jobs.study;
    const r = job.answer;
    const p = job.param;
    for (const id of ['study-plot', 'study-peaks-plot']) {
      const note = document.getElementById(id).querySelector('.panel-msg');
      if (note) note.remove();
    }
    const x = r.values.map((v) => (p.si ? v / p.si : v));
    const xaxis = { ...AXIS, title: { text: p.axis, standoff: 6 }, type: job.log ? 'log' : 'linear', hoverformat: '.4~g' };
    const traces = [];
    const nModes = r.frequencies_hz[0].length;
    const mostOf = (rows, m) => {
      const counts = new Map();
      for (const row of rows) counts.set(row[m], (counts.get(row[m]) || 0) + 1);
      return [...counts].sort((a, b) => b[1] - a[1] || (a[0] === 'mesh' ? -1 : 1))[0][0];
    };
    for (let m = 0; m < nModes; m++) {
      const kind = mostOf(r.kind, m); // along the track, the most frequent (ties: mesh)
      if (kind === 'rigid') continue;
      const cls = mostOf(r.symmetry, m);
      const group = `${cls || 'unclassified'} · ${kind}`;
      traces.push({
        type: 'scatter', mode: x.length > 40 ? 'lines' : 'lines+markers', name: group, legendgroup: group, meta: m,
        x, y: r.frequencies_hz.map((row) => row[m]),
        line: { color: TYPE_COLOR[cls], width: kind === 'mesh' ? 1.9 : 1.2, dash: kind === 'mesh' ? 'solid' : 'dot' }, marker: { size: 4 },
        hovertemplate: `mode ${m + 1} (${group}) %{y:.1f} Hz<extra></extra>`,
      });
    }
    traces.sort((a, b) => a.legendgroup.localeCompare(b.legendgroup)); // legend: A bearing, A mesh, B ...
    const firsts = new Set();
    for (const t of traces) {
      t.showlegend = !firsts.has(t.legendgroup);
      firsts.add(t.legendgroup);
    }
    await Plotly.react('study-plot', traces, layoutBase({
      hovermode: 'closest',
      xaxis,
      yaxis: { ...AXIS, title: { text: 'Natural frequency (Hz)', standoff: 8 }, rangemode: 'tozero' },
      shapes: studyMarker(p),
    }), plotConfig(`helidyn-study-${p.name}`));
    const peaks = r.peak_rms_m && Object.keys(r.peak_rms_m).length > 0;
    const wrap = $('#study-peaks-wrap');
    const wasHidden = wrap.hidden;
    wrap.hidden = !peaks;
    $('#panel-study .study-body').classList.toggle('with-peaks', peaks);
    if (peaks) {
      const outputs = Object.keys(r.peak_rms_m);
      const overall = Math.max(...outputs.map((d) => Math.max(...r.peak_rms_m[d].filter((v) => v != null))));
      const peakTraces = outputs.map((dof) => {
        const y = r.peak_rms_m[dof].map((v) => (v == null ? null : v * UM));
        const zero = !(Math.max(...r.peak_rms_m[dof].filter((v) => v != null)) > 1e-12 * overall);
        return {
          type: 'scatter', mode: x.length > 40 ? 'lines' : 'lines+markers', name: zero ? `${dof} ≡ 0 (round-off)` : dof, x, y,
          customdata: r.peak_frequency_hz[dof], line: { color: colorOf(dof), width: 1.9 }, marker: { size: 5 },
          hovertemplate: `${dof} %{y:.4~g} µm at %{customdata:.1f} Hz<extra></extra>`,
        };
      });
      await Plotly.react('study-peaks-plot', peakTraces, layoutBase({
        hovermode: 'closest',
        xaxis,
        yaxis: { ...AXIS, title: { text: 'Peak RMS (µm)', standoff: 8 }, rangemode: 'tozero' },
        shapes: studyMarker(p),
      }), plotConfig(`helidyn-study-peaks-${p.name}`));
    } else if (!wasHidden) {
      Plotly.purge('study-peaks-plot');
    }
    if (wasHidden === peaks) Plotly.Plots.resize('study-plot'); // its width changed with the second plot
    const b = job.body;
    const minMac = r.mac.length ? Math.min(...r.mac.flat()) : 1;
    const parts = [`${p.label}: ${x.length} values, ${sig(x[0], 4)}–${sig(x[x.length - 1], 4)}${p.unit === '–' ? '' : p.unit === '°' ? '°' : ' ' + p.unit}`];
    parts.push(`modes tracked by MAC (lowest ${fixed(minMac, 2)})`);
    if (p.name === 'mean_stiffness_n_per_m') parts.push(`k_a held at ${sig(b.system.meshes[0].stiffness_amplitude_n_per_m / N_PER_UM, 4)} N/µm`);
    if (peaks) parts.push(`peaks on ${b.n_points} points, ${sig(b.f_min_hz)}–${sig(b.f_max_hz)} Hz`);
    parts.push(`dotted: current value · ${Math.round(job.ms)} ms`);
    $('#study-sub').textContent = parts.join(' · ');
    hook.lastStudy = r;
    hook.lastStudyRequest = b;
    hook.renders.study += 1;
  }

  const markersAt = { ka: null, study: null };
  function moveCurrentMarkers() {
    const p = jobs.study.param;
    const ka = state.params.kaRatio;
    const sv = p ? state.params[p.key] : null;
    const moved = { ka: ka !== markersAt.ka, study: sv !== markersAt.study };
    markersAt.ka = ka;
    markersAt.study = sv;
    if (moved.ka && jobs.stability.answer && $('#stability-plot').data) {
      Plotly.relayout('stability-plot', { shapes: kaMarker() });
      renderTongues(tongueGroups(jobs.stability.answer), Math.max(...jobs.stability.answer.spectral_radius.map((row) => Math.max(...row))));
    }
    if (moved.study && jobs.study.answer && $('#study-plot').data) {
      Plotly.relayout('study-plot', { shapes: studyMarker(p) });
      if ($('#study-peaks-plot').data) Plotly.relayout('study-peaks-plot', { shapes: studyMarker(p) });
    }
  }
  Object.assign(DRAWS, { stability: renderStability, campbell: renderCampbell, study: renderStudy });

  // ---- controls
  function fillStudyParams() {
    const select = $('#study-param');
    const current = select.value || STUDY_PARAMS[0].name;
    const two = twoInputs();
    select.innerHTML = STUDY_PARAMS.map((p) => {
      const off = p.twoInputs && !two;
      return `<option value="${p.name}"${off ? ' disabled' : ''}>${esc(p.label)}${off ? ' (two inputs only)' : ''}</option>`;
    }).join('');
    const keep = STUDY_PARAMS.find((p) => p.name === current && !(p.twoInputs && !two));
    select.value = keep ? keep.name : STUDY_PARAMS[0].name;
    if (!keep || !studyState.shown) showStudyRange(studyParam(select.value));
  }
  function showStudyRange(p) {
    const m = studyState.memory[p.name] || { from: p.from, to: p.to, n: p.n, log: p.log };
    $('#study-from').value = inputText(m.from);
    $('#study-to').value = inputText(m.to);
    $('#study-count').value = String(m.n);
    $(m.log ? '#study-log' : '#study-lin').checked = true;
    for (const id of ['study-from-unit', 'study-to-unit']) document.getElementById(id).textContent = p.unit === '–' ? '(–)' : p.unit;
    studyState.shown = p.name;
  }
  function rememberStudyRange() {
    if (!studyState.shown) return;
    studyState.memory[studyState.shown] = { from: numberIn('study-from'), to: numberIn('study-to'), n: numberIn('study-count'), log: $('#study-log').checked };
  }

  function initAnalyses() {
    for (const id of ['panel-stability', 'panel-campbell', 'panel-study']) observer.observe(document.getElementById(id));
    $('#stability-plot').innerHTML = '<p class="panel-msg"><span>Press <b>Compute</b> to map the spectral radius over mesh frequency and k<sub>a</sub>/k<sub>m</sub>.</span></p>';
    $('#study-plot').innerHTML = '<p class="panel-msg"><span>Choose a parameter and a range, then press <b>Compute</b>.</span></p>';
    $('#stability-tongues tbody').innerHTML = '<tr><td colspan="5" class="empty">–</td></tr>';
    for (const name of ['stability', 'study']) {
      $(`#${name}-form`).addEventListener('submit', (ev) => {
        ev.preventDefault();
        runAnalysis(name);
      });
    }
    $('#campbell-form').addEventListener('submit', (ev) => {
      ev.preventDefault();
      clearTimeout(jobs.campbell.timer);
      jobs.campbell.sentKey = null;
      runAnalysis('campbell');
    });
    const onInput = (name) => () => {
      refreshPanel(name);
      if (name === 'campbell') scheduleCampbell();
    };
    for (const [name, ids] of Object.entries(PANEL_CONTROLS)) {
      for (const id of ids) if (id !== 'study-param') document.getElementById(id).addEventListener(document.getElementById(id).tagName === 'SELECT' ? 'change' : 'input', onInput(name));
    }
    for (const id of ['study-lin', 'study-log', 'study-peaks']) document.getElementById(id).addEventListener('change', onInput('study'));
    $('#stab-f-sweep').addEventListener('change', () => {
      const own = !$('#stab-f-sweep').checked;
      for (const id of ['stab-f-min', 'stab-f-max']) document.getElementById(id).disabled = !own;
      syncStabilityRange();
      refreshPanel('stability');
    });
    $('#study-param').addEventListener('change', () => {
      rememberStudyRange();
      showStudyRange(studyParam($('#study-param').value));
      refreshPanel('study');
    });
    fillStudyParams();
    refreshPanel('stability');
  }

  // ------------------------------------------------------------------ tooth separation (backlash)
  // POST /api/nonlinear-sweep, swept up and down on a coarse grid over the sweep's range.  It takes
  // seconds, so it stays off the live path: it runs when the toggle is switched on, shortly after the
  // backlash is typed and 600 ms after any other change, through a channel of its own (one request in
  // flight, changes meanwhile coalesce into one follow-up; a new stage or switching off drops it).
  // Its branches are drawn on the sweep plot beside the linear curves; the panel lists per mesh the
  // largest time with the teeth apart and where the two branches differ.
  const NL_DEBOUNCE_MS = 600; // after other changes
  const NL_TYPING_MS = 300; // after the backlash value is typed
  const NL_RTOL = 0.05; // branches differ by more than 5 % of the larger (as NonlinearSweep.hysteresis)
  const NL_ROUND_OFF = 1e-9; // RMS below this fraction of the largest are round-off
  const NL_FLAGS = {
    np: { label: 'not periodic', symbol: 'x' },
    sub: { label: 'period k (subharmonic)', symbol: 'diamond-open' },
    unstable: { label: 'unstable', symbol: 'circle-open' },
  };
  const nl = {
    on: false, um: 40, fromFile: null, points: 150, running: false, busyPoints: 0,
    answer: null, body: null, key: null, ms: 0, // the answer drawn, its body and key
    sentKey: null, timer: 0, startedAt: 0, ticker: 0, failure: null,
  };
  CONTROL_IDS.backlash = 'backlash';
  hook.renders.nonlinear = 0;
  Object.assign(hook, { lastNonlinear: null, lastNonlinearRequest: null });

  /** The request the controls describe (null: switched off, or an input is not a number). */
  function nonlinearBody() {
    if (!nl.on || !state.base || !Number.isFinite(nl.um)) return null;
    const cfg = state.sweepCfg;
    if (![cfg.fMin, cfg.fMax].every(Number.isFinite)) return null;
    // every DOF, so that choosing other outputs needs no new computation
    const extra = { f_min_hz: cfg.fMin, f_max_hz: cfg.fMax, n_points: nl.points, directions: ['up', 'down'], outputs: dofNames(state.base) };
    // a file's own backlash is kept as it is (per mesh) until the control is moved
    if (!(nl.fromFile != null && nl.um === nl.fromFile)) extra.backlash_m = nl.um / UM;
    return analysis(extra);
  }
  const nonlinearKey = () => {
    const body = nonlinearBody();
    return body ? JSON.stringify(body) : null;
  };

  const nlChannel = new Channel(
    'backlash',
    () => {
      const body = nonlinearBody();
      if (!body) return null;
      const key = JSON.stringify(body);
      if (key === nl.sentKey) return null; // asked already (answered, or refused)
      nl.sentKey = key;
      return {
        body,
        key,
        run: async (signal) => {
          nlBusy(true, body);
          const t0 = performance.now();
          try {
            return { answer: await api('/api/nonlinear-sweep', body, signal), ms: performance.now() - t0 };
          } catch (err) {
            // api()'s own time limit (not ours: we abort only to drop the request): say so
            if (isAbort(err) && !signal.aborted) throw new Error(`no answer within ${REQUEST_TIMEOUT_MS / 1000} s: choose fewer points or another range`);
            throw err;
          } finally {
            nlBusy(false);
          }
        },
      };
    },
    async (result, meta) => {
      Object.assign(nl, { answer: result.answer, body: meta.job.body, key: meta.job.key, ms: result.ms, failure: null });
      setErrors('backlash', []);
      if (state.sweep) await renderSweep(); // the branches join the sweep plot
      renderNonlinearPanel();
      hook.lastNonlinear = nl.answer;
      hook.lastNonlinearRequest = nl.body;
      hook.renders.nonlinear += 1;
      nlStatus();
    },
    (err) => {
      if (err instanceof ApiError && err.status >= 400 && err.status < 500) {
        nl.failure = 'input';
        setErrors('backlash', nlErrorItems(err));
      } else {
        nl.failure = err instanceof TypeError ? 'server unreachable' : err.message; // TypeError: fetch failed
      }
      nlStatus();
      if (state.sweep && nl.answer) renderSweep(); // the last valid branches, greyed
    },
  );
  nlChannel.after = sweepChannel; // the live sweep goes first
  const nlBefore = hook.inFlight;
  hook.inFlight = () => nlBefore() + (nlChannel.busy ? 1 : 0);
  /** A backlash sweep is running or about to be sent (debounce, follow-up). */
  hook.nonlinearBusy = () => nlChannel.busy || nlChannel.dirty || nl.timer !== 0;

  /** 4xx items: beside the backlash control (with the path, unless it is the backlash itself), and
   * beside the sidebar control that `loc` names. */
  function nlErrorItems(err) {
    if (!err.items.length) return [{ key: 'backlash', msg: err.message }];
    return err.items.flatMap((d) => {
      const loc = Array.isArray(d.loc) ? d.loc : [];
      const p = loc[0] === 'body' ? loc.slice(1) : loc;
      if (p[0] === 'backlash_m' || (p[0] === 'system' && p[1] === 'meshes' && p[3] === 'backlash_m')) return [{ key: 'backlash', msg: d.msg }];
      const own = { key: 'backlash', msg: `${locText(loc) || 'input'}: ${d.msg}` };
      const key = controlForLoc(loc);
      return key ? [own, { key, msg: d.msg }] : [own];
    });
  }

  /** Schedule a computation (when the request differs from the one last sent). */
  function scheduleNonlinear(delay) {
    clearTimeout(nl.timer);
    nl.timer = 0;
    if (!nl.on) return;
    const fire = () => {
      nl.timer = 0;
      if (nonlinearKey() !== nl.sentKey) nlChannel.trigger(null);
      nlStatus();
    };
    if (delay > 0) nl.timer = setTimeout(fire, delay);
    else fire();
  }

  /** Called by changed(): anything may have moved. */
  function nonlinearChanged() {
    if (!nl.on) return;
    scheduleNonlinear(NL_DEBOUNCE_MS);
    nlStatus();
  }

  /** Drop what is in flight (its answer would be for another request). */
  function dropNonlinear() {
    clearTimeout(nl.timer);
    nl.timer = 0;
    if (nlChannel.ctrl) nlChannel.ctrl.abort();
    nlChannel.dirty = false;
    nlChannel.shownSeq = nlChannel.seq;
    nl.sentKey = null;
  }

  /** Called by loadSystem(): a file's backlash goes into the control; the old stage's branches go. */
  function nonlinearLoaded() {
    dropNonlinear();
    Object.assign(nl, { answer: null, body: null, key: null, failure: null });
    setErrors('backlash', []);
    const gaps = (state.base.meshes || []).map((m) => m.backlash_m || 0);
    if (gaps.some((b) => b > 0)) {
      nl.um = Number((gaps.find((b) => b > 0) * UM).toPrecision(12));
      nl.fromFile = nl.um;
      $('#backlash').value = inputText(nl.um);
    } else {
      nl.fromFile = null;
    }
    renderNonlinearPanel();
    if (nl.on) scheduleNonlinear(0);
    nlStatus();
  }

  /** The system to save: with the toggle on, the backlash of the control on every mesh. */
  function withBacklash(system) {
    if (!system || !nl.on || !Number.isFinite(nl.um) || (nl.fromFile != null && nl.um === nl.fromFile)) return system;
    for (const m of system.meshes) m.backlash_m = nl.um / UM;
    return system;
  }

  function nlBusy(busy, body) {
    nl.running = busy;
    $('#backlash-status').classList.toggle('busy', busy);
    $('#panel-backlash').setAttribute('aria-busy', String(busy));
    clearInterval(nl.ticker);
    if (busy) {
      nl.startedAt = performance.now();
      nl.busyPoints = body.n_points * body.directions.length;
      nl.ticker = setInterval(nlStatus, 1000);
    }
    nlStatus();
  }

  function nlStatus() {
    const box = $('#backlash-status');
    const text = $('#backlash-status-text');
    let msg;
    let cls = '';
    const key = nl.on ? nonlinearKey() : null;
    const stale = !!(nl.answer && key !== nl.key);
    if (!nl.on) msg = 'off · the sweep plot is the linear model';
    else if (nl.running) msg = `computing ${nl.busyPoints} points… ${Math.round((performance.now() - nl.startedAt) / 1000)} s`;
    else if (!Number.isFinite(nl.um)) { msg = 'enter a number'; cls = 'err'; }
    else if (key === nl.sentKey && nl.failure === 'input') { msg = 'not computed: see the message above'; cls = 'err'; }
    else if (key === nl.sentKey && nl.failure) { msg = `not computed: ${nl.failure}`; cls = 'err'; }
    else if (nl.timer || (stale && key)) msg = 'inputs changed · recomputing in a moment';
    else if (nl.answer) {
      const apart = nlMaxApart(nl.answer);
      msg = `${nl.answer.frequency_hz.length} points × 2 branches · ${(nl.ms / 1000).toFixed(1)} s · ${apart > 0 ? `teeth apart up to ${fixed(apart * 100, 1)} % of the time` : 'contact never lost'}`;
    } else msg = 'waiting for the sweep…';
    if (text.textContent !== msg) text.textContent = msg;
    box.classList.toggle('err', cls === 'err');
    const panel = $('#panel-backlash');
    if (panel.classList.contains('stale') !== stale) panel.classList.toggle('stale', stale);
  }

  // ---- what the answer says
  const finite = (arr) => arr.filter((v) => v != null && Number.isFinite(v));
  const maxOf = (arr) => Math.max(0, ...finite(arr));
  const nlMaxApart = (a) => Math.max(0, ...Object.values(a.branches).flatMap((b) => Object.values(b.loss_of_contact_fraction).map(maxOf)));
  const nlOverall = (a, field) => Math.max(0, ...Object.values(a.branches).flatMap((b) => Object.values(b[field]).map(maxOf)));
  function motionFlag(multiple, stable) {
    if (multiple === 0) return 'np';
    if (multiple > 1) return 'sub';
    return stable ? '' : 'unstable';
  }
  /** Where up and down differ by more than 5 % of the larger; values at round-off (below 1e-9 of `scale`) never count. */
  function branchesDiffer(up, down, scale) {
    const floor = NL_ROUND_OFF * scale;
    return up.map((u, i) => {
      const d = down[i];
      if (u == null || d == null) return false;
      const larger = Math.max(u, d);
      return larger > floor && Math.abs(u - d) > NL_RTOL * Math.max(larger, floor);
    });
  }
  /** Contiguous runs of `mask` as frequency ranges ("2290–2386 Hz, 3100 Hz"). */
  function runsText(mask, f) {
    const parts = [];
    for (let i = 0; i < mask.length; i++) {
      if (!mask[i]) continue;
      let j = i;
      while (j + 1 < mask.length && mask[j + 1]) j++;
      parts.push(i === j ? fixed(f[i], 0) : `${fixed(f[i], 0)}–${fixed(f[j], 0)}`);
      i = j;
    }
    return parts.length ? parts.join(', ') + ' Hz' : '';
  }

  /** The branches as traces of the sweep plot (none while switched off or before the first answer). */
  function nonlinearTraces() {
    if (!nl.on || !nl.answer || !state.sweepBody) return [];
    const a = nl.answer;
    const stale = nonlinearKey() !== nl.key; // the inputs moved since: greyed until the new answer
    const overall = nlOverall(a, 'rms_m');
    const dot = a.frequency_hz.length <= 60 ? 4.5 : 3; // the up branch's markers
    const seen = new Set();
    const traces = [];
    for (const dof of state.sweepBody.outputs) {
      for (const dir of ['up', 'down']) {
        const b = a.branches[dir];
        if (!b || !b.rms_m[dof]) continue;
        const up = dir === 'up';
        const flags = b.period_multiple.map((k, i) => motionFlag(k, b.stable[i]));
        for (const s of flags) if (s) seen.add(s);
        const zero = !(maxOf(b.rms_m[dof]) > NL_ROUND_OFF * overall);
        const color = colorOf(dof);
        traces.push({
          type: 'scatter', mode: 'lines+markers', name: `${dof} ${dir} (backlash)${zero ? ' ≡ 0' : ''}`,
          x: a.frequency_hz, y: b.rms_m[dof].map((v) => v * UM), opacity: stale ? 0.35 : 1,
          line: { color, width: up ? 2.6 : 1.7, dash: up ? 'solid' : 'dash' },
          marker: {
            color, size: flags.map((s) => (s ? 9 : up ? dot : 0)), symbol: flags.map((s) => (s ? NL_FLAGS[s].symbol : 'circle')),
            line: { color, width: 1.6 },
          },
          customdata: flags.map((s, i) => (s ? ` · ${s === 'sub' ? `period ${b.period_multiple[i]}` : NL_FLAGS[s].label}` : '')),
          hovertemplate: `${dof} ${dir} %{y:.4~g} µm%{customdata}<extra></extra>`,
        });
      }
    }
    for (const s of Object.keys(NL_FLAGS)) {
      if (!seen.has(s)) continue;
      traces.push({
        type: 'scatter', mode: 'markers', name: NL_FLAGS[s].label, x: [null], y: [null], hoverinfo: 'skip',
        marker: { symbol: NL_FLAGS[s].symbol, size: 9, color: '#475467', line: { color: '#475467', width: 1.6 } },
      });
    }
    return traces;
  }
  /** The largest RMS of the chosen outputs on the branches (m; 0 without them), for the log axis. */
  function nonlinearPeak() {
    if (!nl.on || !nl.answer || !state.sweepBody) return 0;
    return Math.max(0, ...Object.values(nl.answer.branches).flatMap((b) => state.sweepBody.outputs.map((d) => (b.rms_m[d] ? maxOf(b.rms_m[d]) : 0))));
  }

  function renderNonlinearPanel() {
    const tbody = $('#backlash-table tbody');
    const a = nl.answer;
    const notes = $('#backlash-notes');
    if (!a) {
      tbody.innerHTML = `<tr><td colspan="9" class="empty">${nl.on ? 'Computing the first sweep…' : 'Switch the nonlinear sweep on in the sidebar.'}</td></tr>`;
      notes.innerHTML = '';
      $('#backlash-sub').innerHTML = '&nbsp;';
      return;
    }
    const body = nl.body;
    const f = a.frequency_hz;
    const up = a.branches.up;
    const down = a.branches.down;
    const meshes = Object.keys(a.static_mesh_force_n);
    const dteScale = nlOverall(a, 'dte_rms_m');
    const peakAt = (arr) => {
      let best = -1;
      arr.forEach((v, i) => { if (v != null && (best < 0 || v > arr[best])) best = i; });
      return best;
    };
    tbody.innerHTML = meshes.map((mesh, m) => {
      const gap = body.backlash_m ?? body.system.meshes[m].backlash_m ?? 0;
      const cells = [up, down].map((b) => {
        const i = peakAt(b.loss_of_contact_fraction[mesh]);
        const v = i >= 0 ? b.loss_of_contact_fraction[mesh][i] : null;
        return v > 0 ? `<td class="num apart">${fixed(v * 100, 1)}</td><td class="num">${fixed(f[i], 0)}</td>` : '<td class="num zero">0</td><td class="num zero">–</td>';
      });
      const df = [up, down].map((b) => (finite(b.dynamic_factor[mesh]).length ? fixed(maxOf(b.dynamic_factor[mesh]), 3) : '–')).join(' / ');
      const differ = runsText(branchesDiffer(up.dte_rms_m[mesh], down.dte_rms_m[mesh], dteScale), f);
      return `<tr><td>${esc(mesh)}</td><td class="num">${sig(gap * UM, 4)}</td><td class="num">${sig(a.static_mesh_force_n[mesh] / 1e3, 4)}</td>` +
        `${cells.join('')}<td class="num">${df}</td><td class="${differ ? 'differ' : 'zero'}">${differ || 'nowhere'}</td></tr>`;
    }).join('');
    // the chosen outputs, motion that is not period-1, contact on the back flank
    const lines = [];
    const rmsScale = nlOverall(a, 'rms_m');
    const outputs = (state.sweepBody ? state.sweepBody.outputs : []).filter((d) => up.rms_m[d]);
    const differing = outputs.map((d) => [d, runsText(branchesDiffer(up.rms_m[d], down.rms_m[d], rmsScale), f)]).filter(([, t]) => t);
    lines.push(differing.length
      ? `RMS of up and down differ (> 5 %): ${differing.map(([d, t]) => `<b>${esc(d)}</b> ${t}`).join(' · ')}`
      : 'RMS of up and down agree (within 5 %) everywhere for the chosen outputs');
    for (const [dir, b] of [['up', up], ['down', down]]) {
      const odd = b.period_multiple.map((k, i) => motionFlag(k, b.stable[i]) !== '');
      const n = odd.filter(Boolean).length;
      if (n) {
        const kinds = ['np', 'sub', 'unstable'].map((s) => [s, b.period_multiple.filter((k, i) => motionFlag(k, b.stable[i]) === s).length]).filter(([, c]) => c);
        lines.push(`${dir}: ${n} point${n > 1 ? 's' : ''} not period-1 (${kinds.map(([s, c]) => `${c} ${NL_FLAGS[s].label}`).join(', ')}) at ${runsText(odd, f)}`);
      }
    }
    const back = Math.max(0, ...[up, down].flatMap((b) => Object.values(b.back_contact_fraction).map(maxOf)));
    if (back > 0) lines.push(`back-flank contact up to ${fixed(back * 100, 1)} % of the time`);
    notes.innerHTML = lines.map((l) => `<span>${l}</span>`).join('');
    const b0 = body.backlash_m != null ? `b = ${sig(body.backlash_m * UM, 4)} µm on every mesh` : "the file's backlash per mesh";
    $('#backlash-sub').textContent = `${f.length} points per branch, ${sig(f[0])}–${sig(f[f.length - 1])} Hz · ${b0} · time integration, swept up and down · ${(nl.ms / 1000).toFixed(1)} s`;
  }

  function initNonlinear() {
    const toggle = $('#backlash-on');
    const input = $('#backlash');
    toggle.checked = false;
    input.value = inputText(nl.um);
    toggle.addEventListener('change', () => {
      nl.on = toggle.checked;
      $('#panel-backlash').hidden = !nl.on;
      if (nl.on) {
        nl.sentKey = null;
        nl.failure = null;
        renderNonlinearPanel();
        if (nl.answer && nonlinearKey() === nl.key) { // switched back on unchanged: the last answer
          nl.sentKey = nl.key;
          renderNonlinearPanel();
          if (state.sweep) renderSweep();
        } else {
          scheduleNonlinear(0);
        }
      } else {
        dropNonlinear();
        setErrors('backlash', []);
        if (state.sweep) renderSweep();
      }
      nlStatus();
    });
    input.addEventListener('input', () => {
      const text = input.value.trim();
      const v = text === '' ? NaN : Number(text);
      nl.um = v;
      nl.failure = null;
      if (!Number.isFinite(v)) {
        clearTimeout(nl.timer);
        nl.timer = 0;
        setErrors('backlash', [{ key: 'backlash', msg: 'enter a number' }]);
      } else {
        setErrors('backlash', []);
        scheduleNonlinear(NL_TYPING_MS);
      }
      nlStatus();
    });
    input.addEventListener('keydown', (ev) => {
      if (ev.key === 'Enter' && Number.isFinite(nl.um)) scheduleNonlinear(0);
    });
    $('#backlash-points').addEventListener('change', () => {
      nl.points = Number($('#backlash-points').value);
      scheduleNonlinear(0);
      nlStatus();
    });
    renderNonlinearPanel();
    nlStatus();
  }

  // ------------------------------------------------------------------ start
  function wire() {
    $('#preset').addEventListener('change', () => {
      const v = $('#preset').value;
      if (v !== '__file__') choosePreset(v);
    });
    $('#upload-button').addEventListener('click', () => $('#upload-system').click());
    $('#upload-system').addEventListener('change', () => {
      const file = $('#upload-system').files[0];
      if (file) uploadFile(file);
      $('#upload-system').value = '';
    });
    $('#download-system').addEventListener('click', () => {
      const system = withBacklash(currentSystem(true));
      if (!system) return setErrors('upload', [{ key: 'system', msg: 'fix the highlighted input first' }]);
      saveFile(`${(system.name || 'stage').replace(/[^A-Za-z0-9_-]+/g, '_')}.json`, JSON.stringify(system, null, 2) + '\n', 'application/json');
    });
    $('#export-csv').addEventListener('click', () => {
      if (state.sweep) saveFile(exportName('csv'), sweepCsv(state.sweep, state.sweepBody), 'text/csv');
    });
    $('#export-json').addEventListener('click', () => {
      if (state.sweep) saveFile(exportName('json'), JSON.stringify({ ...state.sweep, request: state.sweepBody }, null, 1) + '\n', 'application/json');
    });
    const tbody = $('#mode-table tbody');
    tbody.addEventListener('click', (ev) => {
      const tr = ev.target.closest('tr[data-index]');
      if (tr) selectMode(Number(tr.dataset.index), true);
    });
    tbody.addEventListener('keydown', (ev) => {
      const tr = ev.target.closest('tr[data-index]');
      if (!tr) return;
      let target = null;
      if (ev.key === 'ArrowDown') target = tr.nextElementSibling;
      else if (ev.key === 'ArrowUp') target = tr.previousElementSibling;
      else if (ev.key === 'Home') target = tbody.firstElementChild;
      else if (ev.key === 'End') target = tbody.lastElementChild;
      else if (ev.key === 'Enter' || ev.key === ' ') target = tr;
      if (!target) return;
      ev.preventDefault();
      selectMode(Number(target.dataset.index), true);
    });
    $('#show-operating').addEventListener('click', () => {
      if (!Number.isFinite(state.th.f)) return;
      markMode(null, false);
      $('#viewer-sub').textContent = `operating shape at ${sig(state.th.f, 5)} Hz`;
      sendViewer({ view: 'operating', f_mesh_hz: state.th.f });
    });
  }

  function wirePlotClicks() {
    const div = $('#sweep-plot');
    div.on('plotly_click', (ev) => {
      const x = ev.points && ev.points[0] && ev.points[0].x;
      if (!Number.isFinite(x)) return;
      const f = Number(x.toPrecision(6));
      $('#th-frequency').value = inputText(f);
      state.th.f = f;
      clearLocal('thF');
      changed('thF', null);
    });
  }

  // Requests start before plotly.js has been parsed; drawing waits for it.
  const presetsP = api('/api/presets');
  const firstP = api('/api/presets/reference');

  async function start() {
    buildControls();
    wire();
    initAnalyses();
    initNonlinear();
    for (const id of ['panel-df', 'panel-peaks', 'panel-time', 'panel-peak']) observer.observe(document.getElementById(id));
    probeViewer();
    try {
      const [presets, first] = await Promise.all([presetsP, firstP]);
      $('#preset').innerHTML = presets
        .map((p) => `<option value="${esc(p.name)}" title="${esc(p.description)}"${p.name === 'reference' ? ' selected' : ''}>${esc(p.name.replace(/_/g, ' '))} · ${p.gears} gears</option>`)
        .join('');
      await loadSystem(first, 'reference'); // the first requests run while plotly.js is parsed
      await plotlyReady;
      if (!window.Plotly) throw new Error('plotly.js did not load');
      // the sweep plot exists after its first draw; then wire its click
      const waitPlot = async () => {
        for (let i = 0; i < 600 && !$('#sweep-plot').on; i++) await sleep(50);
        if ($('#sweep-plot').on) wirePlotClicks();
      };
      waitPlot();
      hook.ready = true;
    } catch (err) {
      $('#status-text').textContent = 'cannot start: ' + err.message;
      $('#status-dot').className = 'dot err';
    }
  }
  start();
})();
