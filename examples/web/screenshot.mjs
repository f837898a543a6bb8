// Draws a baked GLB with its export in headless Chromium (WebGL2) and writes the canvas as a
// PNG; optionally times frames. Serves this folder at / and FILES at /files/ over loopback
// HTTP (browsers fetch nothing from file://). Uses the system's Chromium (CHROMIUM, default
// /usr/bin/chromium); it never downloads a browser.
//
//   node screenshot.mjs --files DIR --glb boot.glb --shader boot.shader [--raw boot_raw.shader]
//        --out boot_web.png [--raw-out boot_web_raw.png] [--time 20] [--size 1024]
//        [--page-shot page.png]   (the whole page, raw | normalized side by side with --raw)
// Prints one JSON line: the renderer (WebGL's unmasked renderer) and, with --time, the median
// frame milliseconds of the normalized and the raw look (their frames alternating).
import http from 'node:http';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
const args = {};
for (let i = 2; i < process.argv.length; i += 2) args[process.argv[i].replace(/^--/, '')] = process.argv[i + 1];
for (const required of ['files', 'glb', 'shader', 'out']) {
  if (!args[required]) { console.error(`screenshot.mjs: --${required} is required`); process.exit(2); }
}
const types = { '.html': 'text/html', '.js': 'text/javascript', '.mjs': 'text/javascript', '.json': 'application/json',
  '.png': 'image/png', '.glb': 'model/gltf-binary', '.bin': 'application/octet-stream', '.glsl': 'text/plain' };
const roots = [['/files/', path.resolve(args.files)], ['/', here]];
const server = http.createServer((req, res) => {
  const url = decodeURIComponent(new URL(req.url, 'http://localhost').pathname);
  for (const [prefix, root] of roots) {
    if (!url.startsWith(prefix)) continue;
    const file = path.join(root, url.slice(prefix.length));
    if (!file.startsWith(root) || !fs.existsSync(file) || !fs.statSync(file).isFile()) break;
    res.writeHead(200, { 'content-type': types[path.extname(file)] || 'application/octet-stream' });
    fs.createReadStream(file).pipe(res);
    return;
  }
  res.writeHead(404);
  res.end();
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const port = server.address().port;

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--use-gl=angle', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist', '--no-sandbox'],
});
let status = 0;
try {
  const page = await browser.newPage();
  const logs = [];
  page.on('console', (m) => logs.push(`${m.type()}: ${m.text()}`));
  page.on('pageerror', (e) => logs.push(`pageerror: ${e.message}`));
  const query = new URLSearchParams({ glb: `/files/${args.glb}`, shader: `/files/${args.shader}` });
  if (args.raw) query.set('raw', `/files/${args.raw}`);
  if (args.size) { query.set('width', args.size); query.set('height', args.size); }
  if (args['page-shot']) query.set('compare', '1');
  await page.goto(`http://127.0.0.1:${port}/index.html?${query}`);
  await page.waitForFunction(() => document.title.startsWith('gabornorm ready') || document.title.startsWith('gabornorm error'), null, { timeout: 120000 });
  const title = await page.title();
  if (!title.startsWith('gabornorm ready')) throw new Error(`${title}\n${logs.join('\n')}`);
  const save = async (which, file) => {
    const url = await page.evaluate((w) => window.gabornorm.png(w), which);
    fs.writeFileSync(file, Buffer.from(url.split(',')[1], 'base64'));
  };
  if (args['page-shot']) {
    // The page as a person sees it (raw | normalized with --raw).
    await page.evaluate(() => window.gabornorm.show());
    await page.setViewportSize(await page.evaluate(() => { const c = document.getElementById('view'); return { width: c.width, height: c.height }; }));
    await page.screenshot({ path: args['page-shot'] });
  }
  await save('normalized', args.out);
  if (args.raw && args['raw-out']) await save('raw', args['raw-out']);
  const report = {
    renderer: await page.evaluate(() => {
      const gl = document.getElementById('view').getContext('webgl2');
      const ext = gl.getExtension('WEBGL_debug_renderer_info');
      return ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
    }),
    warnings: logs.filter((l) => !l.startsWith('log:')).slice(0, 20),
  };
  if (args.time) {
    const looks = args.raw ? ['normalized', 'raw'] : ['normalized'];
    report.median_ms = await page.evaluate(([w, n]) => window.gabornorm.time(w, n), [looks, Number(args.time)]);
  }
  console.log(JSON.stringify(report));
} catch (e) {
  console.error(`screenshot.mjs: ${e.message}`);
  status = 1;
} finally {
  await browser.close();
  server.close();
}
process.exit(status);
