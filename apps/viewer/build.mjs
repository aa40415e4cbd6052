// Builds the viewer's page (README.md): src/main.js and three.js bundled by esbuild into one
// classic script (an IIFE: file:// pages may not load modules), placed inside src/viewer.html.
// Usage: node build.mjs OUTPUT_HTML
import {build} from 'esbuild';
import {mkdirSync, readFileSync, renameSync, writeFileSync} from 'node:fs';
import {dirname, join} from 'node:path';
import {fileURLToPath} from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const out = process.argv[2];
if (!out) {
  console.error('usage: node build.mjs OUTPUT_HTML');
  process.exit(2);
}
const result = await build({
  entryPoints: [join(here, 'src/main.js')],
  bundle: true,
  format: 'iife',
  minify: true,
  target: ['chrome100', 'firefox100'],
  legalComments: 'eof',
  write: false,
  logLevel: 'warning',
});
const script = result.outputFiles[0].text.replaceAll('</script', '<\\/script');
const page = readFileSync(join(here, 'src/viewer.html'), 'utf8');
const marker = '/*BUNDLE*/';
if (!page.includes(marker)) throw new Error('src/viewer.html lacks ' + marker);
const html = page.replace(marker, () => script);
mkdirSync(dirname(out), {recursive: true});
writeFileSync(out + '.tmp', html);
renameSync(out + '.tmp', out);
