// Bundles the web console into OUT (default ../../build/web/client): app.js
// (three.js and the app, one ES module), index.html and style.css. Run by
// the build (web/CMakeLists.txt) after `npm ci`; no CDN, works offline.
import { copyFileSync, mkdirSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
let esbuild;
try {
  esbuild = await import('esbuild');
} catch {
  console.error(`web client: ${join(here, 'node_modules')} has no esbuild: run make setup (npm ci)`);
  process.exit(1);
}
const out = resolve(process.argv[2] ?? join(here, '../../build/web/client'));
mkdirSync(out, { recursive: true });
await esbuild.build({
  entryPoints: [join(here, 'src/main.js')],
  bundle: true,
  format: 'esm',
  target: 'es2020',
  minify: true,
  sourcemap: true,
  legalComments: 'linked',
  outfile: join(out, 'app.js'),
  logLevel: 'warning',
});
for (const file of ['index.html', 'style.css', 'favicon.svg']) copyFileSync(join(here, 'src', file), join(out, file));
console.log(`web client bundled into ${out}`);
