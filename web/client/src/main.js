// Cairn's web console: the design view (the same session the studio edits)
// and the operator console. The page only shows the session and records
// requests through the API; the server's session does the work and streams
// what changed over the WebSocket, so every open page stays in sync.
import { ApiError, call, operatorName, operatorToken, setOperatorToken, subscribe } from './api.js';
import { drawCostChart } from './chart.js';
import { DesignView } from './view3d.js';

const $ = (id) => document.getElementById(id);
const state = { plan: null, job: null, execution: null, simulation: null, log: [], library: [] };
let view = null;
let selected = -1;
let tab = 'design';
const stoneColors = () => new Map(state.library.map((s) => [s.id, s.color]));

// The 3-D view shows the design, or on the console's tab the cell as built.
function refreshView() {
  if (tab === 'console' && state.execution?.active) {
    view?.showExecution(state.execution, stoneColors());
  } else {
    view?.setPlacements(placements(), stoneColors());
  }
}

function placements() {
  return state.plan?.plan?.placements ?? [];
}

function report(error) {
  const text = error instanceof ApiError ? `${error.message} (${error.status})` : String(error);
  const item = document.createElement('li');
  item.className = 'error';
  item.textContent = text;
  $('log').prepend(item);
  return text;
}

// A request from a button: its refusal goes to the log; null then.
async function act(method, path, body, options) {
  try {
    return await call(method, path, body, options);
  } catch (error) {
    report(error);
    return null;
  }
}

// ---- design ----

function renderPlan() {
  const list = $('placements');
  list.replaceChildren();
  const all = placements();
  for (let i = all.length - 1; i >= 0; --i) {
    const p = all[i];
    const item = document.createElement('li');
    item.value = i;
    item.className = `${p.status}${i === selected ? ' selected' : ''}`;
    item.dataset.index = i;
    item.textContent = `${p.stone_id} — ${p.status}${p.candidates?.tried ? `, cost ${p.cost.total.toFixed(3)}` : ''}`;
    item.addEventListener('click', () => select(i));
    list.append(item);
  }
  $('undo').disabled = !state.plan?.undo;
  $('undo').title = state.plan?.undo ? `Undo ${state.plan.undo}` : 'Nothing to undo';
  $('redo').disabled = !state.plan?.redo;
  if (tab === 'design') refreshView();
  drawCostChart($('chart'), all);
  renderSelection();
  const drop = state.plan?.drop_test;
  const verdict = $('overlay-verdict');
  if (drop && drop.current) {
    verdict.className = `verdict ${drop.stands ? 'stands' : 'falls'}`;
    verdict.textContent = drop.stands
      ? `Stands — Bullet, MuJoCo and equilibrium agree (load factor ${drop.equilibrium.load_factor.toFixed(2)})`
      : `Falls — ${[!drop.bullet.stands && 'Bullet', !drop.mujoco.stands && 'MuJoCo',
                    !drop.equilibrium.feasible && 'equilibrium'].filter(Boolean).join(', ')} say it does not stand`;
  } else {
    verdict.className = 'verdict hidden';
  }
}

function select(index) {
  selected = index;
  view?.highlight(index);
  renderPlan();
}

function renderSelection() {
  const p = placements()[selected];
  $('selection').classList.toggle('hidden', !p);
  if (!p) return;
  $('selection-title').textContent = `${selected}: ${p.stone_id} (${p.status})`;
  const stone = state.library.find((s) => s.id === p.stone_id);
  $('selection-stone').textContent = stone
    ? `${stone.mass.toFixed(3)} kg, ${stone.size.map((d) => (d * 100).toFixed(1)).join(' × ')} cm, ` +
      `friction ${stone.friction.toFixed(2)}, density ${stone.density.toFixed(0)} kg/m³; ` +
      `rests on ${p.supported_by ?? 'ground'}, support ${((p.cost.support_area ?? 0) * 1e4).toFixed(1)} cm²`
    : 'not in the loaded library';
  const rows = [['term', 'value', 'weight', 'weighted']];
  for (const t of p.weighted_terms ?? []) {
    rows.push([t.name, t.term.toFixed(3), t.weight.toFixed(3), t.weighted.toFixed(3)]);
  }
  rows.push(['total', '', '', p.cost.total.toFixed(3)]);
  $('selection-terms').replaceChildren(...rows.map((cells, r) => {
    const tr = document.createElement('tr');
    for (const cell of cells) {
      const td = document.createElement(r === 0 ? 'th' : 'td');
      td.textContent = cell;
      tr.append(td);
    }
    return tr;
  }));
  $('lock').textContent = p.status === 'locked' ? 'Unlock' : 'Lock';
}

function renderJob() {
  const job = state.job;
  $('job').classList.toggle('hidden', !job?.running);
  if (job?.running) {
    $('job-label').textContent = `${job.label}: ${job.stage ?? ''}`;
    $('job-progress').value = job.progress ?? 0;
  }
  for (const id of ['propose', 'plan-tower', 'drop-test']) $(id).disabled = Boolean(job?.running);
}

function renderLibrary() {
  const grid = $('library');
  grid.replaceChildren(...state.library.map((stone) => {
    const figure = document.createElement('figure');
    const img = document.createElement('img');
    img.src = stone.thumbnail;
    img.alt = stone.id;
    img.loading = 'lazy';
    const caption = document.createElement('figcaption');
    caption.textContent = `${stone.id} ${(stone.mass).toFixed(2)} kg`;
    figure.append(img, caption);
    return figure;
  }));
}

function renderLog(entries, replace) {
  const list = $('log');
  if (replace) list.replaceChildren();
  for (const entry of entries) {
    const item = document.createElement('li');
    item.className = entry.level;
    item.textContent = entry.text;
    list.prepend(item);
  }
  while (list.children.length > 60) list.lastChild.remove();
}

// ---- operator console ----

function renderExecution() {
  const e = state.execution;
  if (!e) return;
  if (tab === 'console') refreshView();
  $('exec-status').textContent = e.active ? e.status.replace('_', ' ') + (e.busy ? ' (robot working)' : '') : 'not started';
  $('exec-count').textContent = e.active ? `${e.placed} of ${e.requested} placed` : '';
  const pending = e.pending;
  $('pending').classList.toggle('hidden', !pending || e.busy);
  if (pending) {
    $('pending-text').textContent =
      `Step ${pending.step}: ${pending.stone_id} — margin ${pending.margin.passed} of ${pending.margin.trials}` +
      ` with the robot's error, cost ${pending.cost.total.toFixed(3)}, ` +
      `${pending.verified ? 'verified' : 'UNVERIFIED'}, ${pending.followed_plan ? 'from the plan' : 'planned again'}`;
  }
  $('exec-rows').replaceChildren(...(e.rows ?? []).map((row) => {
    const tr = document.createElement('tr');
    tr.className = row.state;
    for (const cell of [row.step, row.stone_id, row.state, row.approved_by, row.failure]) {
      const td = document.createElement('td');
      td.textContent = cell;
      tr.append(td);
    }
    return tr;
  }));
}

async function operatorAct(path, body) {
  $('exec-error').textContent = '';
  try {
    return await call('POST', path, body, { operator: true });
  } catch (error) {
    $('exec-error').textContent = report(error);
    return null;
  }
}

// ---- messages from the server ----

function apply(message) {
  switch (message.type) {
    case 'state':
      Object.assign(state, { plan: message.plan, job: message.job, execution: message.execution,
                             simulation: message.simulation });
      renderLog(message.log ?? [], true);
      renderPlan(); renderJob(); renderExecution(); renderSimulation();
      break;
    case 'plan': state.plan = message.plan; renderPlan(); break;
    case 'job': state.job = message.job; renderJob(); break;
    case 'execution': state.execution = message.execution; renderExecution(); break;
    case 'simulation': state.simulation = message.simulation; renderSimulation(); break;
    case 'frame': state.simulation = message.simulation; renderSimulation(); view?.setPoses(message.poses); break;
    case 'log': renderLog(message.entries, false); break;
    default: break;
  }
  if (message.type === 'plan' || message.type === 'state') refreshLibraryIfChanged();
}

function renderSimulation() {
  $('play').textContent = state.simulation?.playing ? 'Pause' : 'Play';
}

let libraryFolder = null;
async function refreshLibraryIfChanged() {
  if (!state.plan || state.plan.library === libraryFolder) return;
  libraryFolder = state.plan.library;
  state.library = (await call('GET', '/api/library')).stones;
  renderLibrary();
  renderPlan();
}

function showTab(name) {
  tab = name;
  for (const button of document.querySelectorAll('.tab')) button.classList.toggle('active', button.dataset.tab === name);
  $('design').classList.toggle('hidden', name !== 'design');
  $('console').classList.toggle('hidden', name !== 'console');
  refreshView();
}

// ---- wiring ----

function wire() {
  $('propose').onclick = () => act('POST', '/api/jobs/propose');
  $('plan-tower').onclick = () => act('POST', '/api/jobs/plan-tower', { count: Number($('tower-count').value) });
  $('drop-test').onclick = () => act('POST', '/api/jobs/drop-test');
  $('undo').onclick = () => act('POST', '/api/undo');
  $('redo').onclick = () => act('POST', '/api/redo');
  $('job-cancel').onclick = () => act('POST', '/api/jobs/current/cancel');
  $('play').onclick = () => act('POST', '/api/simulation', { action: state.simulation?.playing ? 'pause' : 'play' });
  $('accept').onclick = () => act('PATCH', `/api/placements/${selected}`, { status: 'accepted' });
  $('lock').onclick = () => act('PATCH', `/api/placements/${selected}`,
                                { status: placements()[selected]?.status === 'locked' ? 'unlocked' : 'locked' });
  $('remove').onclick = async () => { if (await act('DELETE', `/api/placements/${selected}`)) select(-1); };
  for (const button of document.querySelectorAll('.tab')) button.onclick = () => showTab(button.dataset.tab);
  $('operator').value = operatorName();
  const showToken = () => {
    $('token-state').textContent = operatorToken()
      ? `Token set for this tab; approving as ${operatorName()}.`
      : 'Approving needs the token cairn serve printed at its first start.';
  };
  $('token-save').onclick = () => { setOperatorToken($('token').value.trim(), $('operator').value.trim() || 'operator'); $('token').value = ''; showToken(); };
  showToken();
  $('exec-start').onclick = () => operatorAct('/api/execution/start', { operator: operatorName() });
  $('exec-stop').onclick = () => operatorAct('/api/execution/stop', { operator: operatorName() });
  $('exec-resume').onclick = () => operatorAct('/api/execution/resume', {});
  const decide = (verb, extra = {}) => {
    const p = state.execution?.pending;
    if (!p) return;
    // What this page showed: the executor refuses it if anything changed since.
    operatorAct(`/api/execution/${verb}`, { operator: operatorName(), step: p.step,
                                            plan_revision: p.plan_revision, state_hash: p.state_hash, ...extra });
  };
  $('approve').onclick = () => decide('approve');
  $('reject-skip').onclick = () => decide('reject', { choice: 'skip' });
  $('reject-replan').onclick = () => decide('reject', { choice: 'replan' });
  $('journal-load').onclick = async () => {
    const journal = await act('GET', '/api/execution/journal');
    // One line per entry: its time, what happened, and who decided where.
    $('journal').replaceChildren(...journal.entries.map((entry) => {
      const item = document.createElement('li');
      const time = entry.time ? new Date(entry.time).toLocaleTimeString() : '';
      const what = entry.event === 'transition'
        ? `step ${entry.step} ${entry.stone ?? ''} → ${entry.state}` : entry.event;
      const who = entry.operator ? ` by ${entry.operator} (${entry.face || 'unknown face'})` : '';
      item.textContent = `${time} ${what}${who}${entry.reason ? ' — ' + entry.reason : ''}`;
      item.title = JSON.stringify(entry);
      return item;
    }));
  };
}

window.addEventListener('DOMContentLoaded', () => {
  view = new DesignView($('view'), { onPick: select });
  window.cairn = { view, state, tab: () => tab };  // for the end-to-end tests and the curious
  wire();
  subscribe(apply, (live) => {
    $('connection').textContent = live ? 'live' : 'reconnecting…';
    $('connection').classList.toggle('live', live);
  });
});
