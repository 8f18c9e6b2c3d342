// Bundles the viewer into ONE self-contained HTML file: src/main.js (three.js, uPlot and the page's
// code) as an inline classic script, uPlot's and the page's CSS inline. No external request.
//   node build.mjs [OUT.html]      (default: dist/viewer.html)
import * as esbuild from 'esbuild';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const out = path.resolve(process.argv[2] || path.join(here, 'dist', 'viewer.html'));

const result = await esbuild.build({
  entryPoints: [path.join(here, 'src', 'main.js')],
  bundle: true,
  format: 'iife',
  minify: true,
  target: ['chrome100', 'firefox100', 'safari15'],
  legalComments: 'eof',
  write: false,
  logLevel: 'warning',
});
let js = result.outputFiles[0].text;
// An inline script ends at the first "</script": keep the bundle from containing one.
js = js.replace(/<\/(script)/gi, '<\\/$1');

const css = [
  fs.readFileSync(path.join(here, 'node_modules', 'uplot', 'dist', 'uPlot.min.css'), 'utf8'),
  fs.readFileSync(path.join(here, 'src', 'style.css'), 'utf8'),
].join('\n');

const template = fs.readFileSync(path.join(here, 'src', 'index.html'), 'utf8');
const html = template
  .replace('/*@CSS@*/', () => css.replace(/<\/(style)/gi, '<\\/$1'))
  .replace('/*@JS@*/', () => js);
if (html.includes('/*@CSS@*/') || html.includes('/*@JS@*/')) throw new Error('template placeholders left');
for (const m of html.matchAll(/\b(?:src|href)\s*=\s*["']?(https?:|\/\/)/gi)) {
  throw new Error(`external reference in the bundle: ${m[0]}`);
}
fs.mkdirSync(path.dirname(out), { recursive: true });
fs.writeFileSync(out + '.tmp', html);
fs.renameSync(out + '.tmp', out);
console.log(`viewer: wrote ${out} (${(html.length / 1024).toFixed(0)} KiB)`);
