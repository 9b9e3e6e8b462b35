// A screenshot of the `anacomp serve` page (docs/img/serve.png is made so):
//
//   node tests/e2e/shot.mjs ANACOMP OUT.png SECONDS [ELEMENT] -- SERVE_ARGS...
//
// serves SERVE_ARGS (a patch, maybe --sheet SHEET), presses OP and waits
// until SECONDS of computer time are on the scope (0: stays in IC), selects
// ELEMENT in the diagram if given, and writes the page as a PNG. Script
// errors on the page are printed and make the exit code 1.
import { writeFileSync } from "node:fs";
import { cleanup, openPage, poll, startServer } from "./cdp.mjs";

const sep = process.argv.indexOf("--");
const [anacomp, out, seconds, element] = process.argv.slice(2, sep < 0 ? undefined : sep);
const serveArgs = sep < 0 ? [] : process.argv.slice(sep + 1);
if (!anacomp || !out || seconds === undefined) {
  console.error("usage: shot.mjs ANACOMP OUT.png SECONDS [ELEMENT] -- SERVE_ARGS...");
  process.exit(2);
}
let bad = false;
setTimeout(() => { console.error("shot: timed out"); cleanup(); process.exit(1); }, 90000);
try {
  const base = await startServer(anacomp, serveArgs);
  const page = await openPage({ width: 1280, height: 960 });
  page.onException((e) => { console.error("script error on the page:", e); bad = true; });
  await page.send("Page.navigate", { url: base });
  const loaded = await poll(page, `typeof patch !== "undefined" && patch !== null && document.querySelectorAll("#static tr").length > 1`, 30000);
  if (!loaded.ok) throw new Error("the page did not load: " + JSON.stringify(loaded.v));
  if (Number(seconds) > 0) {
    await page.js(`document.querySelector("[data-mode=op]").click()`);
    const t = Number(seconds);
    const ran = await poll(page, `trace.t.length > 0 && trace.t[trace.t.length - 1] >= ${t}`, 60000);
    if (!ran.ok) throw new Error("the run did not get there: " + JSON.stringify(ran.v));
  }
  if (element) {
    await page.js(`document.querySelector('#graph g[data-id="${element}"]').dispatchEvent(new MouseEvent("click", { bubbles: true }))`);
  }
  await poll(page, `false`, 500);
  const png = await page.send("Page.captureScreenshot", { format: "png" });
  writeFileSync(out, Buffer.from(png.data, "base64"));
  console.log(`wrote ${out}`);
} catch (e) {
  console.error("shot:", e.message);
  bad = true;
}
cleanup();
process.exit(bad ? 1 : 0);
