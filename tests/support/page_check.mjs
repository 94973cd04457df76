// Drives a cyclify results page in headless Chromium (puppeteer-core with the system
// browser) and prints one JSON object of what it saw: console errors, every request's URL,
// the rows, what sorting, filtering and the detail did, whether the preview animates, and
// the time until the page was usable. Screenshots go to SHOTS_DIR.
// Usage: node page_check.mjs PAGE.html SHOTS_DIR
import { createRequire } from "module";
import path from "path";
import { execSync } from "child_process";

const [page_path, shots] = process.argv.slice(2);
const moduleDir = process.env.PUPPETEER_MODULE || path.join(execSync("npm root -g").toString().trim(), "puppeteer-core");
const require = createRequire(import.meta.url);
const puppeteer = require(moduleDir);
const browserPath = process.env.CHROMIUM || "/usr/bin/chromium";

const out = { console_errors: [], page_errors: [], requests: [], failed_requests: [] };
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

const browser = await puppeteer.launch({
  executablePath: browserPath,
  headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--allow-file-access-from-files"],
});
try {
  const page = await browser.newPage();
  await page.setViewport({ width: 1400, height: 1000 });
  page.on("console", (m) => { if (m.type() === "error") out.console_errors.push(m.text()); });
  page.on("pageerror", (e) => out.page_errors.push(String(e)));
  page.on("request", (r) => out.requests.push(r.url()));
  page.on("requestfailed", (r) => out.failed_requests.push(r.url() + " " + (r.failure() ? r.failure().errorText : "")));
  const url = "file://" + path.resolve(page_path);
  const t0 = Date.now();
  await page.goto(url, { waitUntil: "load", timeout: 60000 });
  await page.waitForFunction(() => document.body.dataset.ready === "1", { timeout: 60000 });
  out.load_ms = Date.now() - t0;
  out.ready_ms = await page.evaluate(() => window.cyclifyReady);
  await showAll(page);
  out.complete_ms = Date.now() - t0;
  // Usable: the first rows' pictures drawn and a click answered.
  out.rows = await page.$$eval("#rows tr", (t) => t.length);
  out.data_rows = await page.evaluate(() => JSON.parse(document.getElementById("cyclify-data").textContent).rows.length);
  out.drawn_pictures = await page.$$eval("#rows tr[data-drawn] svg", (s) => s.length);
  out.count_text = await page.$eval("#count", (e) => e.textContent);
  await page.screenshot({ path: path.join(shots, "page.png") });

  const complete = () => showAll(page);
  const column = async (i) => {
    await complete();
    return page.$$eval("#rows tr:not([hidden])", (rows, i) => rows.map((r) => r.children[i].textContent.trim()), i);
  };
  const header = await page.$$eval("#head th", (t) => t.map((x) => x.dataset.key));
  const ix = (k) => header.indexOf(k);
  const light = process.env.PAGE_LIGHT === "1";
  // Sorting: by name ascending, then descending; by step (numbers) descending.
  await page.click('#head th[data-key="name"]');
  const sortStart = Date.now();
  out.names_ascending = await column(ix("name"));
  out.sort_ms = Date.now() - sortStart;
  if (!light) {
    await page.click('#head th[data-key="name"]');
    out.names_descending = await column(ix("name"));
  }
  await page.click('#head th[data-key="step"]');
  await page.click('#head th[data-key="step"]');
  out.step_descending = await column(ix("step"));
  out.sort_state = await page.$eval('#head th[data-key="step"]', (t) => t.getAttribute("aria-sort"));
  // Filtering: each verdict, a class, a text.
  out.verdicts = await column(ix("verdict"));
  for (const v of light ? ["met"] : ["met", "missed", "error", "fail"]) {
    await page.select("#f-verdict", v);
    out["filter_" + v] = await column(ix("verdict"));
  }
  await page.select("#f-verdict", "");
  if (!light) {
    await page.select("#f-class", "gait");
    out.filter_gait = await column(ix("class"));
    await page.select("#f-class", "");
  }
  await page.type("#f-text", process.env.PAGE_TEXT || "walk");
  out.filter_text = await column(ix("name"));
  out.filter_text_query = process.env.PAGE_TEXT || "walk";
  await page.$eval("#f-text", (e) => { e.value = ""; e.dispatchEvent(new Event("input")); });
  out.after_clear = (await column(0)).length;

  // The detail of the first clip that has a loop.
  await page.select("#f-verdict", "met");
  const first = await page.$("#rows tr:not([hidden])");
  if (first) {
    await first.click();
    await page.waitForSelector("#detail:not([hidden])");
    await page.waitForFunction(() => document.querySelector("#d-methods table"), { timeout: 20000 });
    out.detail_title = await page.$eval("#d-title", (e) => e.textContent);
    out.detail_methods = await page.$$eval("#d-methods table tr", (t) => t.length - 1);
    out.detail_command = await page.$eval("#d-cmd", (e) => e.textContent);
    out.detail_links = await page.$$eval("#d-body .links a", (a) => a.map((x) => x.getAttribute("href")));
    out.detail_reason = await page.$eval("#d-reason", (e) => e.textContent);
    out.detail_plots = await page.$$eval("#d-plots svg", (s) => s.length);
    const frameA = await page.$eval("#d-loop", (c) => c.toDataURL());
    const rawA = await page.$eval("#d-raw", (c) => c.toDataURL());
    await new Promise((r) => setTimeout(r, 400));
    const frameB = await page.$eval("#d-loop", (c) => c.toDataURL());
    const rawB = await page.$eval("#d-raw", (c) => c.toDataURL());
    out.preview_animates = frameA !== frameB;
    out.raw_animates = rawA !== rawB;
    out.preview_label = await page.$eval("#d-loop-play", (e) => e.textContent);
    await page.screenshot({ path: path.join(shots, "detail.png") });
    await page.keyboard.press("Escape");
    out.detail_closed = await page.$eval("#detail", (d) => d.hidden);
  }
  // A detail opened from the address (#clip=ID).
  const id = await page.evaluate(() => JSON.parse(document.getElementById("cyclify-data").textContent).rows[0].id);
  await page.goto(url + "#clip=" + id, { waitUntil: "load" });
  await page.waitForFunction(() => document.body.dataset.ready === "1");
  out.hash_opens_detail = await page.$eval("#detail", (d) => !d.hidden);
} finally {
  await browser.close();
}
console.log(JSON.stringify(out));
