// Opens a bake's report.html in headless Chromium (Debian's chromium, driven by playwright-core,
// which downloads no browser) and checks what a reader would: every line listed with its status,
// sorting by a column reorders the table, a line's video loads and lasts as long as the line, no
// request leaves file://, the console stays clean. Saves a full-page screenshot.
//
//   NODE_PATH=.../node_modules node report_page_test.js OUT_DIR EXPECT_JSON SCREENSHOT_PNG
//
// EXPECT_JSON: {"lines": {"<id>": {"status": "done", "frames": 75, "fps": 25, "video": true}, ...}}
'use strict';
const { chromium } = require('playwright-core');
const fs = require('fs');
const path = require('path');

const [outDir, expectFile, screenshot] = process.argv.slice(2);
const expected = JSON.parse(fs.readFileSync(expectFile, 'utf8'));
const failures = [];
const check = (ok, what) => { if (!ok) failures.push(what); };

(async () => {
  const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium', args: ['--no-sandbox', '--disable-dev-shm-usage'] });
  const page = await browser.newPage({ viewport: { width: 1600, height: 900 } });
  const consoleErrors = [];
  const foreign = [];
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(String(e)));
  page.on('request', (r) => { if (!r.url().startsWith('file://')) foreign.push(r.url()); });
  await page.goto('file://' + path.resolve(outDir, 'report.html'));
  // The page as a reader first sees it (failures first, nothing opened), for the README.
  if (screenshot) await page.screenshot({ path: screenshot, fullPage: true });

  // Every line, with its status.
  const rows = await page.$$eval('#lines tbody', (bodies) =>
    bodies.map((b) => ({ id: b.rows[0].cells[1].textContent, status: b.getAttribute('data-status') })));
  const ids = Object.keys(expected.lines);
  check(rows.length === ids.length, `table lists ${rows.length} lines, expected ${ids.length}`);
  for (const id of ids) {
    const row = rows.find((r) => r.id === id);
    check(row && row.status === expected.lines[id].status, `line ${id}: status ${row && row.status}, expected ${expected.lines[id].status}`);
  }
  // Failed lines first.
  const firstOk = rows.findIndex((r) => r.status !== 'failed');
  check(!rows.slice(firstOk < 0 ? rows.length : firstOk).some((r) => r.status === 'failed'), 'a failed line is listed after a finished one');

  // Sorting by "duration (s)": ascending, then descending on a second click.
  const durations = async () => page.$$eval('#lines tbody', (bodies) =>
    bodies.map((b) => parseFloat(b.rows[0].cells[4].getAttribute('data-value'))).filter((v) => !isNaN(v)));
  const header = page.locator('#lines thead th', { hasText: 'duration (s)' });
  await header.click();
  const up = await durations();
  check(up.length >= 2 && up.every((v, i) => i === 0 || up[i - 1] <= v), `not ascending after one click: ${up}`);
  await header.click();
  const down = await durations();
  check(down.every((v, i) => i === 0 || down[i - 1] >= v), `not descending after two clicks: ${down}`);

  // Filtering by status.
  const failedCount = ids.filter((id) => expected.lines[id].status === 'failed').length;
  const filterBy = failedCount ? 'failed' : 'done';
  await page.selectOption('#status', filterBy);
  const shown = await page.$$eval('#lines tbody', (bodies) => bodies.filter((b) => !b.hidden).length);
  const filtered = ids.filter((id) => expected.lines[id].status === filterBy).length;
  check(shown === filtered, `status filter "${filterBy}" shows ${shown} lines, expected ${filtered}`);
  await page.selectOption('#status', '');

  // Each line's video loads, and lasts as long as the line (within a frame).
  for (const id of ids.filter((i) => expected.lines[i].video)) {
    const e = expected.lines[id];
    const duration = await page.evaluate(async (lineId) => {
      const body = document.getElementById('line-' + lineId);
      const details = body.querySelector('details');
      const toggled = new Promise((resolve) => details.addEventListener('toggle', resolve, { once: true }));
      details.open = true;  // the page makes the video element when a line is opened
      await toggled;
      const v = body.querySelector('video');
      if (!v) return -1;
      if (v.readyState < 1)
        await new Promise((resolve, reject) => {
          v.addEventListener('loadedmetadata', resolve, { once: true });
          v.addEventListener('error', () => reject(new Error('video error ' + (v.error && v.error.code))), { once: true });
        });
      if (!(v.videoWidth > 0 && v.videoHeight > 0)) throw new Error('the file has no picture (' + v.videoWidth + 'x' + v.videoHeight + ')');
      return v.duration;
    }, id).catch((err) => { failures.push(`line ${id}: ${err.message}`); return -1; });
    check(Math.abs(duration - e.frames / e.fps) <= 1 / e.fps + 1e-6, `line ${id}: video lasts ${duration} s, the line ${e.frames / e.fps} s`);
  }

  // Hostile strings show as text: no script of theirs ran, and the text is on the page.
  const alerted = await page.evaluate(() => window.__alerted === true);
  check(!alerted, 'a script from a line ran');
  if (expected.text) {
    const body = await page.textContent('body');
    check(body.includes(expected.text), `the page does not show ${expected.text} as text`);
  }

  check(foreign.length === 0, `requests left file://: ${foreign.join(', ')}`);
  check(consoleErrors.length === 0, `console errors: ${consoleErrors.join(' | ')}`);
  await browser.close();
  if (failures.length) {
    for (const f of failures) console.error('FAIL: ' + f);
    process.exit(1);
  }
  console.log(`report.html: ${rows.length} lines, sorting, filter and ${ids.filter((i) => expected.lines[i].video).length} video(s) checked`);
})().catch((err) => { console.error(err); process.exit(2); });
