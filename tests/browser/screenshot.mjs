// Screenshot of a page in Debian's headless chromium, once it has settled: used by the
// integration test `web::the_browser_view_draws_the_live_run` on the web viewer that
// `dmp-ibvs run --serve-web` serves.
//
// node screenshot.mjs URL OUT.png [TIMEOUT_SECONDS [MIN_SECONDS]]
//
// Waits for the viewer's canvas, then takes a shot every 2 s until two in a row have (nearly)
// the same size after at least MIN_SECONDS (default 8), or the timeout passes; writes the last
// one and prints what it waited for. Exits non-zero when the page never drew a canvas.
import { chromium } from "playwright-core";
import { writeFileSync } from "node:fs";

const [url, out, timeoutText, minText] = process.argv.slice(2);
if (!url || !out) {
  console.error("usage: node screenshot.mjs URL OUT.png [TIMEOUT_SECONDS [MIN_SECONDS]]");
  process.exit(2);
}
const timeout = 1000 * Number(timeoutText ?? 90);
const least = 1000 * Number(minText ?? 8);
const started = Date.now();
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  args: [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--no-first-run",
  ],
});
let status = 0;
try {
  const page = await browser.newPage({ viewport: { width: 1600, height: 1000 } });
  page.on("pageerror", (e) => console.log(`page error: ${e.message}`));
  await page.goto(url, { timeout });
  await page.waitForSelector("canvas", { timeout });
  const drawn = Date.now();
  let previous = 0;
  let shot;
  for (;;) {
    await page.waitForTimeout(2000);
    shot = await page.screenshot();
    const settled =
      Date.now() - drawn >= least && Math.abs(shot.length - previous) <= 0.01 * shot.length;
    previous = shot.length;
    if (settled || Date.now() - started >= timeout) {
      console.log(
        `${settled ? "settled" : "timed out"} ${((Date.now() - started) / 1000).toFixed(1)} s after loading, canvas after ${((drawn - started) / 1000).toFixed(1)} s; ${shot.length} bytes`,
      );
      break;
    }
  }
  writeFileSync(out, shot);
} catch (e) {
  console.error(`no screenshot: ${e.message}`);
  status = 1;
} finally {
  await browser.close();
}
process.exit(status);
