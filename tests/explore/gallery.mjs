// The sweep gallery in headless Chromium (Debian's), driven by playwright-core
// from the web client's npm packages: a real `cairn explore` of 6 tasks with
// thumbnails, then OUT/index.html opened from the file system as a user
// opens it on a cluster's shared folder. Checks: no console errors, every
// task's row and thumbnail (loaded, not broken), the contact sheet, and a
// column that sorts on a click. Its screenshot is the user guide's.
//   node gallery.mjs --cairn BIN --library DIR --client-packages DIR --out DIR
import { execFileSync } from 'node:child_process';
import { mkdirSync, rmSync, writeFileSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import { pathToFileURL } from 'node:url';

import { check, launchChromium, parseArgs } from '../browser.mjs';

const args = parseArgs(['cairn', 'library', 'client-packages', 'out']);

// ---- the sweep ----
const out = args.out;
rmSync(out, { recursive: true, force: true });
mkdirSync(out, { recursive: true });
const spec = join(out, 'gallery-sweep.json');
writeFileSync(spec, JSON.stringify({
  schema: 'cairn.explore/1',
  library: args.library,
  structures: [{ kind: 'tower', stones: 3 }],
  presets: ['default', 'paper'],
  seeds: { from: 1, count: 3 },
}, null, 2));
const sweep = join(out, 'sweep');
execFileSync(args.cairn, ['explore', spec, '-o', sweep, '--jobs', '2', '--quiet'], { stdio: 'inherit' });
const results = JSON.parse(readFileSync(join(sweep, 'results.json'), 'utf8'));
check(results.done === 6, `the sweep finished its 6 tasks (${results.done})`);

// ---- the page ----
const browser = await launchChromium(args['client-packages'], ['--allow-file-access-from-files']);
try {
  const page = await browser.newPage({ viewport: { width: 1500, height: 1000 } });
  const errors = [];
  page.on('pageerror', (error) => errors.push(String(error)));
  page.on('console', (message) => { if (message.type() === 'error') errors.push(message.text()); });
  page.on('requestfailed', (request) => errors.push(`failed to load ${request.url()}`));
  await page.goto(pathToFileURL(join(sweep, 'index.html')).href);
  await page.waitForFunction(
    () => [...document.images].every((img) => img.complete), null, { timeout: 20000 });

  const rows = await page.$$eval('#results tbody tr', (trs) => trs.length);
  check(rows === 6, `one row per task (${rows})`);
  const thumbnails = await page.$$eval('#results tbody img',
    (imgs) => imgs.map((img) => ({ src: img.getAttribute('src'), width: img.naturalWidth })));
  check(thumbnails.length === 6, `every task shows a thumbnail (${thumbnails.length})`);
  check(thumbnails.every((t) => t.width > 0), 'every thumbnail loaded');
  const ids = new Set(results.results.map((r) => r.id));
  check(thumbnails.every((t) => ids.has(t.src.split('/')[1])), 'each thumbnail is its task\'s');
  const sheet = await page.$eval('img.sheet', (img) => img.naturalWidth);
  check(sheet > 0, 'the contact sheet loaded');

  // Sorting: a click on "height cm" orders the rows by height, a second reverses it.
  const column = await page.$$eval('#results th', (ths) => ths.findIndex((th) => th.textContent === 'height cm'));
  const heights = () => page.$$eval('#results tbody tr',
    (trs, c) => trs.map((tr) => parseFloat(tr.cells[c].dataset.v)), column);
  await page.click(`#results th:nth-child(${column + 1})`);
  const up = await heights();
  check(up.every((h, i) => i === 0 || up[i - 1] <= h), `rows sort by height (${up.join(', ')})`);
  await page.click(`#results th:nth-child(${column + 1})`);
  const down = await heights();
  check(down.every((h, i) => i === 0 || down[i - 1] >= h), 'a second click reverses the order');

  await page.click(`#results th:nth-child(1)`);  // back to rank order for the picture
  await page.screenshot({ path: join(out, 'explore-gallery.png') });
  check(errors.length === 0, `no console errors${errors.length ? ': ' + errors.join(' | ') : ''}`);
} finally {
  await browser.close();
}
