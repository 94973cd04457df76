// The load time of a cyclify results page in headless Chromium (puppeteer-core, the system
// browser): until the page's script has drawn the summary and the first rows (usable), until
// the load event, until every row is in the table, and a sort by a column answered.
// Usage: node scripts/page_time.mjs PAGE.html
import { createRequire } from "module";
import path from "path";
import { execSync } from "child_process";

const require = createRequire(import.meta.url);
const puppeteer = require(path.join(execSync("npm root -g").toString().trim(), "puppeteer-core"));
// Scrolls to the end of the table until every row is in it, then back to the top.
async function showAll(page) {
  await page.evaluate(async () => {
    while (document.body.dataset.complete !== "1") {
      window.scrollTo(0, document.body.scrollHeight);
      await new Promise((r) => requestAnimationFrame(() => r()));
    }
    window.scrollTo(0, 0);
  });
}

const browser = await puppeteer.launch({ executablePath: process.env.CHROMIUM || "/usr/bin/chromium", headless: true, args: ["--no-sandbox", "--disable-gpu"] });
try {
  const page = await browser.newPage();
  await page.setViewport({ width: 1400, height: 1000 });
  const t0 = Date.now();
  await page.goto("file://" + path.resolve(process.argv[2]), { waitUntil: "load", timeout: 120000 });
  const load = Date.now() - t0;
  const usable = await page.evaluate(() => window.cyclifyReady);
  await showAll(page);
  const complete = Date.now() - t0;
  const rows = await page.$$eval("#rows tr", (t) => t.length);
  const t1 = Date.now();
  await page.click('#head th[data-key="step"]');
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => r())));
  const sort = Date.now() - t1;
  console.log(`page of ${rows} clips: usable after ${Math.round(usable)} ms, load event ${load} ms, every row in ${complete} ms, a sort answered in ${sort} ms`);
} finally {
  await browser.close();
}
