// End-to-end test of the web console in headless Chromium (Debian's), driven
// by playwright-core from the client's npm packages, against a real
// `cairn serve`. Each step leaves a screenshot in --out (the user guide's
// "Web console" pictures). Run by ctest (tests/web/CMakeLists.txt):
//   node e2e.mjs --cairn BIN --library DIR --client-packages DIR --out DIR
import { spawn } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, rmSync } from 'node:fs';
import { join } from 'node:path';

import { launchChromium, parseArgs } from '../browser.mjs';

const args = parseArgs(['cairn', 'library', 'client-packages', 'out']);

const out = args.out;
rmSync(out, { recursive: true, force: true });
mkdirSync(out, { recursive: true });
const checks = [];
function check(ok, what) {
  checks.push({ ok, what });
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) process.exitCode = 1;
}

// Waits (up to `timeout` ms) for `condition` in `page`, as check `what`: a
// timeout is recorded as that check failing, then ends the run (the later
// steps build on it).
async function waitCheck(page, condition, what, timeout = 30000) {
  try {
    await page.waitForFunction(condition, null, { timeout });
  } catch (error) {
    check(false, `${what}: ${String(error.message).split('\n')[0]}`);
    throw error;
  }
  check(true, what);
}

// ---- the server: a fresh project on the built-in stones ----
const readyFile = join(out, 'ready.json');
const server = spawn(args.cairn, ['serve', '--bind', '127.0.0.1:0', '--project', join(out, 'e2e.cairn'),
  '--library', args.library, '--state-folder', join(out, 'state'), '--ready-file', readyFile,
  '--duration', '600'], { stdio: ['ignore', 'pipe', 'pipe'] });
let serverLog = '';
server.stdout.on('data', (d) => { serverLog += d; });
server.stderr.on('data', (d) => { serverLog += d; });
const deadline = Date.now() + 60000;
while (!existsSync(readyFile)) {
  if (Date.now() > deadline || server.exitCode !== null) {
    console.error(`e2e: cairn serve did not start:\n${serverLog}`);
    process.exit(1);
  }
  await new Promise((r) => setTimeout(r, 100));
}
const { url } = JSON.parse(readFileSync(readyFile, 'utf8'));
const token = readFileSync(join(out, 'state', 'serve-token'), 'utf8').trim();

const browser = await launchChromium(args['client-packages'],
  ['--disable-quic', '--use-angle=swiftshader', '--enable-unsafe-swiftshader']);
try {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await context.newPage();
  const pageErrors = [];
  page.on('pageerror', (error) => pageErrors.push(String(error)));
  page.on('console', (message) => {
    // The refused start (step 5) is meant to answer 401.
    if (message.type() === 'error' && !message.text().includes('status of 401')) pageErrors.push(message.text());
  });
  const shot = (name, which = page) => which.screenshot({ path: join(out, `web-${name}.png`) });

  // 1. The page opens, goes live, shows the library's thumbnails.
  await page.goto(`${url}/`);
  await page.waitForSelector('#connection.live', { timeout: 20000 });
  await page.waitForFunction(() => {
    const images = [...document.querySelectorAll('#library img')];
    return images.length > 0 && images.every((img) => img.complete && img.naturalWidth > 0);
  }, null, { timeout: 60000 });
  const thumbnails = await page.locator('#library img').count();
  check(thumbnails === 12, `the library shows its 12 thumbnails (${thumbnails})`);

  // 2. Propose a stone: its ghost appears in the 3-D view.
  await page.click('#propose');
  await page.waitForFunction(() => window.cairn.view.ghostCount() === 1, null, { timeout: 120000 });
  await page.waitForTimeout(500);
  // The 3-D canvas is not blank: read its pixels back.
  const distinct = await page.evaluate(() => {
    const source = document.getElementById('view');
    const copy = document.createElement('canvas');
    copy.width = source.width;
    copy.height = source.height;
    const context = copy.getContext('2d');
    context.drawImage(source, 0, 0);
    const pixels = context.getImageData(0, 0, copy.width, copy.height).data;
    const colours = new Set();
    for (let i = 0; i < pixels.length; i += 4 * 97) colours.add((pixels[i] << 16) | (pixels[i + 1] << 8) | pixels[i + 2]);
    return colours.size;
  });
  check(distinct > 50, `the 3-D view is drawn (${distinct} distinct colours sampled)`);
  check(await page.locator('#placements li.proposed').count() === 1, 'the stack lists the proposal');
  await shot('proposal');

  // 3. Accept it, run the drop test, see the verdict.
  await page.click('#placements li');
  await page.click('#accept');
  await page.waitForFunction(() => window.cairn.view.ghostCount() === 0 && window.cairn.view.stoneCount() === 1);
  await page.click('#drop-test');
  await page.waitForSelector('#overlay-verdict:not(.hidden)', { timeout: 120000 });
  const verdict = await page.textContent('#overlay-verdict');
  check(/Stands|Falls/.test(verdict), `the drop test shows its verdict: "${verdict}"`);
  await shot('drop-test');

  // The server's own picture of the design (the project's renderer, headless).
  const [status, type, bytes] = await page.evaluate(async () => {
    const response = await fetch('/api/render.png?width=320&height=240&view=front');
    return [response.status, response.headers.get('content-type'), (await response.arrayBuffer()).byteLength];
  });
  check(status === 200 && type === 'image/png' && bytes > 2000, `GET /api/render.png draws the design (${status}, ${bytes} bytes)`);

  // 4. A second page stays in sync with the first.
  const second = await context.newPage();
  await second.goto(`${url}/`);
  await second.waitForSelector('#connection.live');
  await waitCheck(second, () => window.cairn.view.stoneCount() === 1, 'a late page gets the whole design first', 20000);

  // 5. The operator console: refused without the token, approves with it.
  await page.click('#tab-console');
  await page.click('#exec-start');
  await waitCheck(page, () => document.getElementById('exec-error').textContent.includes('401'),
                  'starting without the token is refused (401)');
  await shot('console-refused');
  await page.fill('#token', token);
  await page.fill('#operator', 'e2e operator');
  await page.click('#token-save');
  await page.click('#exec-start');
  await page.waitForSelector('#pending:not(.hidden)', { timeout: 120000 });
  await waitCheck(page, () => window.cairn.view.ghostCount() === 1,
                  "the console's view previews the next placement as a ghost", 20000);
  await shot('console-awaiting');
  await page.click('#approve');
  await waitCheck(page, () => window.cairn.state.execution?.placed === 1, 'approving with the token places the stone', 120000);
  // The second page saw the execution too.
  await waitCheck(second, () => window.cairn.state.execution?.placed === 1, 'the second page saw the stone placed', 20000);
  await page.waitForFunction(() => window.cairn.state.execution?.status === 'finished', null, { timeout: 60000 });
  await waitCheck(page, () => window.cairn.view.stoneCount() === 1 && window.cairn.view.ghostCount() === 0,
                  'the stack in the view grew by the placed stone', 20000);
  await page.click('#journal-load');
  await page.waitForFunction(() => document.querySelectorAll('#journal li').length > 0);
  const journal = await page.textContent('#journal');
  check(journal.includes('→ approved by e2e operator (web)'),
        'the journal records the web face and the operator');
  await shot('console-placed');
  // 6. On a tablet: touch, the console's buttons large enough for a finger.
  const tablet = await browser.newContext({ viewport: { width: 1024, height: 768 }, hasTouch: true, isMobile: true });
  const pad = await tablet.newPage();
  await pad.goto(`${url}/`);
  await pad.waitForSelector('#connection.live');
  await pad.tap('#tab-console');
  const height = await pad.evaluate(() => document.getElementById('exec-start').getBoundingClientRect().height);
  check(height >= 44, `on a tablet the console's buttons are finger-sized (${height.toFixed(0)} px >= 44)`);
  await shot('tablet-console', pad);
  await tablet.close();
  check(pageErrors.length === 0, `no errors in the pages${pageErrors.length ? ': ' + pageErrors.join(' | ') : ''}`);
} finally {
  await browser.close();
  server.kill('SIGTERM');
}
const failed = checks.filter((c) => !c.ok).length;
console.log(`e2e: ${checks.length - failed} of ${checks.length} checks passed`);
if (failed > 0) console.log(serverLog);
