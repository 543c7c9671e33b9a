// What every browser test shares (tests/web/e2e.mjs, tests/explore/gallery.mjs):
// its --name value arguments, Debian's Chromium driven by playwright-core
// from the web client's npm packages, and ok/FAIL check lines.
import { existsSync } from 'node:fs';
import { join } from 'node:path';
import { pathToFileURL } from 'node:url';

// The `--name value` pairs of the command line; exits naming the first of
// `required` that is missing.
export function parseArgs(required) {
  const args = Object.fromEntries(process.argv.slice(2).reduce((pairs, word, i, all) => {
    if (word.startsWith('--')) pairs.push([word.slice(2), all[i + 1]]);
    return pairs;
  }, []));
  for (const name of required) {
    if (!args[name]) {
      console.error(`${process.argv[1]}: --${name} is required`);
      process.exit(1);
    }
  }
  return args;
}

// Headless Chromium ($CAIRN_CHROMIUM, else Debian's /usr/bin/chromium)
// through the client's playwright-core; `extraArgs` added to the usual ones.
export async function launchChromium(clientPackages, extraArgs = []) {
  const chromiumPath = process.env.CAIRN_CHROMIUM ?? '/usr/bin/chromium';
  if (!existsSync(chromiumPath)) {
    console.error(`${chromiumPath} is missing: make setup installs Debian's chromium`);
    process.exit(1);
  }
  const { chromium } = await import(
    pathToFileURL(join(clientPackages, 'node_modules/playwright-core/index.mjs')).href);
  return chromium.launch({
    executablePath: chromiumPath,
    args: ['--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking',
           '--disable-component-update', '--disable-sync', ...extraArgs],
  });
}

// One check line; a failed one makes the process exit non-zero at the end.
export function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) process.exitCode = 1;
  return ok;
}
