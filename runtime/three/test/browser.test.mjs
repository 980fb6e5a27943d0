// The example page in headless Chromium (Debian's package, driven by playwright-core: no
// browser download), served from a loopback server started here: it loads the iguana esk
// wrote with its live sets without a console error, a scripted drag on a controller changes
// the character's pixels, and the toggle plays the baked clip. The screenshot goes to
// ESK_RUNTIME_SCREENSHOT when set (the README's picture).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { createServer } from 'node:http';
import { appendFileSync, existsSync, readFileSync, writeFileSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import { extname, join, normalize } from 'node:path';
import { fileURLToPath } from 'node:url';

const root = fileURLToPath(new URL('..', import.meta.url));
const expected = process.env.ESK_RUNTIME_EXPECTED_DIR;
const findChromium = () => {
  if (process.env.CHROMIUM) return process.env.CHROMIUM;
  for (const name of ['chromium', 'chromium-browser']) {
    try {
      return execFileSync('which', [name], { encoding: 'utf8' }).trim();
    } catch {}
  }
  return null;
};
const chromium = findChromium();
const why = !chromium ? 'no chromium (apt-get install chromium)' : !expected || !existsSync(`${expected}/iguana.glb`) ? 'no ESK_RUNTIME_EXPECTED_DIR with iguana.glb' : null;
if (why && process.env.ESK_REQUIRE_BROWSER === '1') throw new Error(`browser test: ${why}`);
if (why && process.env.ESK_SKIP_LOG) appendFileSync(process.env.ESK_SKIP_LOG, `runtime example page: ${why}\n`);

const types = { '.html': 'text/html', '.js': 'text/javascript', '.mjs': 'text/javascript', '.glb': 'model/gltf-binary', '.json': 'application/json' };

function serve() {
  const server = createServer((request, response) => {
    const path = decodeURIComponent(new URL(request.url, 'http://localhost').pathname);
    const file = path === '/iguana.glb' ? `${expected}/iguana.glb` : join(root, normalize(path));
    if (!file.startsWith(root) && path !== '/iguana.glb') return response.writeHead(403).end();
    if (!existsSync(file)) {
      console.log(`404 ${path}`);
      return response.writeHead(404).end();
    }
    response.writeHead(200, { 'content-type': types[extname(file)] ?? 'application/octet-stream' });
    response.end(readFileSync(file));
  });
  return new Promise((resolve) => server.listen(0, '127.0.0.1', () => resolve(server)));
}

test('the example page renders the iguana and a drag moves it', { skip: why ?? false, timeout: 120_000 }, async () => {
  const { chromium: browserType } = await import('playwright-core');
  const server = await serve();
  const browser = await browserType.launch({
    executablePath: chromium,
    headless: true,
    args: ['--headless', '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
  try {
    const page = await browser.newPage({ viewport: { width: 900, height: 600 } });
    const errors = [];
    page.on('console', (message) => { if (message.type() === 'error') errors.push(message.text()); });
    page.on('pageerror', (error) => errors.push(error.message));
    const url = `http://127.0.0.1:${server.address().port}/example/index.html?file=/iguana.glb`;
    await page.goto(url);
    await page.waitForFunction(() => window.eskReady === true, null, { timeout: 60_000 });
    assert.deepEqual(errors, []);
    assert.equal(await page.evaluate(() => window.eskExample.live()), true, 'the live sets load');
    const handles = await page.evaluate(() => window.eskExample.handles());
    assert.ok(handles.includes('Crawling'), `${handles}`);
    await page.evaluate(() => window.eskExample.snapshot());
    const start = await page.evaluate(() => window.eskExample.screenPosition('Crawling'));
    await page.mouse.move(start.x, start.y);
    await page.mouse.down();
    for (let i = 1; i <= 10; i++) await page.mouse.move(start.x + 6 * i, start.y - 3 * i);
    await page.mouse.up();
    await page.waitForTimeout(200);
    const shot = await page.screenshot();
    if (process.env.ESK_RUNTIME_SCREENSHOT) writeFileSync(process.env.ESK_RUNTIME_SCREENSHOT, shot);
    const changed = await page.evaluate(() => window.eskExample.changedPixels());
    console.log(`a 67-pixel drag of "Crawling" changed ${changed} of the character's pixels`);
    assert.ok(changed > 500, `${changed} pixels changed`);
    await page.click('#mode');
    assert.equal(await page.textContent('#mode'), 'Baked clip');
    await page.waitForTimeout(300);
    assert.deepEqual(errors, []);
  } finally {
    await browser.close();
    server.close();
  }
});
