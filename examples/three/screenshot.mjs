// Screenshot of the viewer in headless chromium (puppeteer-core on the system browser, WebGL
// on SwiftShader): node screenshot.mjs URL OUT.png WIDTH HEIGHT [CHROMIUM]. Waits for the
// viewer's title to become `ready`; fails on `error: ...` or after 60 s.
import puppeteer from 'puppeteer-core';

const [url, out, width, height, exe] = process.argv.slice(2);
const browser = await puppeteer.launch({
  executablePath: exe || '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--disable-gpu-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist',
    '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-quic'],
});
try {
  const page = await browser.newPage();
  page.on('console', (m) => console.error('page:', m.text()));
  page.on('pageerror', (e) => console.error('page error:', e.message));
  await page.setViewport({ width: Number(width), height: Number(height), deviceScaleFactor: 1 });
  await page.goto(url);
  await page.waitForFunction(() => document.title === 'ready' || document.title.startsWith('error'), { timeout: 60000 });
  const title = await page.title();
  if (title !== 'ready') throw new Error(title);
  const canvas = await page.$('canvas');
  await canvas.screenshot({ path: out });
} finally {
  await browser.close();
}
