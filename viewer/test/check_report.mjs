// Opens the generated report (report/index.html) in headless Chromium (playwright-core, the system's
// /usr/bin/chromium) from file:// with every request other than the page refused, and checks that it
// is self-contained and quick: no console or page error, no request besides the page (and data:
// URIs), every <img> decoded, the plots' inline SVG present, and the load event within 2 s.
//
//   node check_report.mjs --page report/index.html [--chromium PATH] [--max-ms 2000]
//
// Prints one "ok ..." or "FAIL ..." line per check and exits 1 when one fails.
import { chromium } from 'playwright-core';
import { resolve } from 'node:path';
import { pathToFileURL } from 'node:url';

const args = { chromium: process.env.SM_CHROMIUM || '/usr/bin/chromium', maxMs: 2000 };
for (let i = 2; i < process.argv.length; i++) {
  const a = process.argv[i];
  if (a === '--page') args.page = process.argv[++i];
  else if (a === '--chromium') args.chromium = process.argv[++i];
  else if (a === '--max-ms') args.maxMs = Number(process.argv[++i]);
  else {
    console.error('check_report.mjs: unknown argument ' + a);
    process.exit(2);
  }
}
if (!args.page) {
  console.error('usage: node check_report.mjs --page report/index.html [--chromium PATH] [--max-ms MS]');
  process.exit(2);
}
let failed = false;
const check = (ok, what, detail = '') => {
  if (!ok) failed = true;
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}${detail ? ': ' + detail : ''}`);
};
const pageUrl = pathToFileURL(resolve(args.page)).href;
const browser = await chromium.launch({
  executablePath: args.chromium,
  headless: true,
  args: ['--no-sandbox', '--disable-background-networking', '--disable-component-update', '--disable-sync',
         '--no-first-run'],
});
try {
  const context = await browser.newContext({ viewport: { width: 1200, height: 900 } });
  const page = await context.newPage();
  const errors = [], requests = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push('page error: ' + e.message));
  page.on('request', (r) => {
    if (r.url() !== pageUrl && !r.url().startsWith('data:')) requests.push(r.url());
  });
  await context.route(/^(?!file:|data:)/, (route) => route.abort());  // nothing leaves the machine
  const t0 = Date.now();
  await page.goto(pageUrl, { waitUntil: 'load' });
  const ms = Date.now() - t0;
  const images = await page.evaluate(() => Array.from(document.images).map((i) => ({ ok: i.complete && i.naturalWidth > 0 })));
  const svgs = await page.evaluate(() => document.querySelectorAll('svg').length);
  const tables = await page.evaluate(() => document.querySelectorAll('table').length);
  check(errors.length === 0, 'no console or page error', errors.join(' | '));
  check(requests.length === 0, 'no request besides the page', requests.join(' '));
  check(images.length > 0 && images.every((i) => i.ok), 'every image decoded', `${images.filter((i) => i.ok).length} of ${images.length}`);
  check(svgs > 0, 'inline SVG plots', `${svgs}`);
  check(tables > 0, 'tables', `${tables}`);
  check(ms < args.maxMs, `loaded within ${args.maxMs} ms`, `${ms} ms`);
} finally {
  await browser.close();
}
process.exit(failed ? 1 : 0);
