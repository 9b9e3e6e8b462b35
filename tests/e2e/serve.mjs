// End-to-end test of `anacomp serve` in headless Chromium, driven over the
// DevTools protocol on a pipe (--remote-debugging-pipe: no WebSocket, no npm
// packages; any Node.js from 18 on).
//
//   node tests/e2e/serve.mjs ANACOMP PATCH [SCREENSHOT.png]
//
// ANACOMP is the binary, PATCH a patch file the test may edit (pass a copy
// of patches/damped_oscillator_scaled.ron: the test saves to it and changes
// it behind the server's back). Needs /usr/bin/chromium (Debian's
// `chromium`; CHROMIUM overrides). Prints one line per check and the frame
// rate measured; exits 0 when every check passed, 1 otherwise.
import { readFileSync, writeFileSync } from "node:fs";
import { cleanup, openPage, poll, startServer } from "./cdp.mjs";

const [anacomp, patchFile, shot] = process.argv.slice(2);
if (!anacomp || !patchFile) {
  console.error("usage: serve.mjs ANACOMP PATCH [SCREENSHOT.png]");
  process.exit(2);
}
const DEADLINE_S = 110;
const started = Date.now();
let failed = false;
const deadline = setTimeout(() => {
  console.error(`FAIL e2e: timed out after ${DEADLINE_S} s`);
  cleanup();
  process.exit(1);
}, DEADLINE_S * 1000);

function check(ok, what) {
  console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
  if (!ok) failed = true;
  return ok;
}

async function main() {
  const original = readFileSync(patchFile, "utf8");
  const base = await startServer(anacomp, [patchFile]);
  const page = await openPage();
  page.onException((e) => check(false, "no script error on the page: " + e));
  const { send, js } = page;
  // poll until the expression is true; generous: the machine may be loaded
  const until = async (expr, what, ms = 20000) => {
    const r = await poll(page, expr, ms);
    return check(r.ok, r.ok ? what : `${what} (last: ${JSON.stringify(r.v)})`);
  };
  const setValue = (sel, value, ev = "change") => js(`(() => { const i = document.querySelector(${JSON.stringify(sel)}); i.value = ${JSON.stringify(String(value))}; i.dispatchEvent(new Event(${JSON.stringify(ev)})); })()`);
  const click = (sel) => js(`document.querySelector(${JSON.stringify(sel)}).dispatchEvent(new MouseEvent("click", { bubbles: true }))`);
  const lastT = () => js(`trace.t.length ? trace.t[trace.t.length - 1] : -1`);
  const open = async () => {
    await send("Page.navigate", { url: base });
    await until(`typeof patch !== "undefined" && patch !== null && document.querySelectorAll("#pots input.pot").length === 4`, "the page loads the patch: a 4-decimal field per pot");
  };

  await open();
  await until(`document.querySelector("#pot-P_X0 input.pot").value === "1.0000" && document.querySelectorAll("#pots input.knob").length === 4`, "P_X0 shows 1.0000, and every pot has a knob");
  await until(`document.querySelectorAll("#lamps .lamp").length === 3`, "an overload lamp per amplifier");
  await until(`document.querySelectorAll("#graph polygon").length === 3 && document.querySelectorAll("#graph circle.el").length === 4`,
    "the diagram: triangles for the 3 amplifiers, circles for the 4 pots");
  await until(`["I1", "I2"].every((id) => document.querySelector('#graph g[data-id="' + id + '"] rect')) && !document.querySelector('#graph g[data-id="INV"] rect')`,
    "integrators carry the capacitor mark, the inverter not");
  await until(`document.querySelectorAll("#graph path.edge").length >= 8 && document.querySelectorAll("#graph path.edge.back").length >= 1`, "wires, with the feedback paths marked");
  await click("#zoom-fit");
  await until(`Number(document.querySelector("#graph").getAttribute("width")) <= document.querySelector("#graphbox").clientWidth`, "the diagram fits its box on request");
  const w = await js(`Number(document.querySelector("#graph").getAttribute("width"))`);
  await click("#zoom-in");
  await until(`Number(document.querySelector("#graph").getAttribute("width")) > ${w}`, "and zooms in");
  await js(`setZoom(1)`);
  await until(`document.querySelectorAll("#static tr").length === 8`, "the static check table");
  await until(`document.querySelector("#scaling").textContent.includes("±1 m") && document.querySelector("#scaling").textContent.includes("βt = 1")`,
    "the scaling: each trace's factor and full scale, the time scale");
  await until(`document.querySelector("[data-mode=ic]").classList.contains("on")`, "starts in IC");

  // OP in real time (speed 1): the trace moves, at 30 frames/s or more
  await click("[data-mode=op]");
  await until(`document.querySelector("[data-mode=op]").classList.contains("on")`, "OP lights up");
  await until(`trace.t.length > 20 && trace.t[trace.t.length - 1] > 0.2`, "the scope receives samples over SSE");
  await until(`(() => { const x = trace.v[0]; return x.length > 20 && Math.max(...x) - Math.min(...x) > 0.1; })()`, "the trace moves");
  const rate = await js(`new Promise((r) => { const f = frames, d = draws, t = performance.now(); setTimeout(() => r([(frames - f) * 1000 / (performance.now() - t), (draws - d) * 1000 / (performance.now() - t)]), 2000); })`);
  console.log(`frames/s received ${rate[0].toFixed(1)}, scope redraws/s ${rate[1].toFixed(1)} (over 2 s of wall time, speed 1)`);
  check(rate[0] >= 30 && rate[1] >= 30, "at least 30 frames a second while running in real time");
  await until(`document.querySelector("#status").textContent.includes("frames/s") && !document.querySelector("#status").textContent.includes(" 0 frames/s")`, "the status line shows the frame rate");

  // problem units on problem time; volts on request
  await until(`document.querySelector("#legend").textContent.includes("0.25 m/div")`, "the scope's scale is in problem units (x: 0.25 m/div)");
  await click("#volts");
  await until(`document.querySelector("#legend").textContent.includes("2.5 V/div")`, "and in volts with the toggle");
  await click("#volts");

  // turn a pot: P_VEL to 0 stops x where it is, and the run goes on (a
  // fresh run first, so that 10 s of it are left however slow this was)
  await click("[data-mode=ic]");
  await until(`document.querySelector("[data-mode=ic]").classList.contains("on")`, "IC resets");
  await click("[data-mode=op]");
  await until(`trace.t.length > 0 && trace.t[0] === 0 && trace.t[trace.t.length - 1] > 0.3`, "OP again: a fresh run");
  const run = await js(`run`);
  await setValue("#pot-P_VEL input.knob", "0", "change");
  await until(`patch.patch.elements.P_VEL.Pot.setting === 0 && document.querySelector("#pot-P_VEL input.pot").value === "0.0000"`, "the knob sets P_VEL to 0.0000");
  const tEdit = await lastT();
  await until(`(() => { const n = trace.t.length, x = trace.v[0]; if (trace.t[n - 1] < ${tEdit} + 0.5) return false;
    const k = trace.t.findIndex((t) => t > ${tEdit} + 0.1); return x.slice(k).every((v) => v === x[n - 1]); })()`,
    "turning the pot changes the trace: x holds still after it");
  check(await js(`run === ${run} && trace.t[0] === 0`), "the edit took effect on the running machine (same run, no restart)");
  await setValue("#pot-P_VEL input.pot", "0.2");
  await until(`patch.patch.elements.P_VEL.Pot.setting === 0.2`, "the field sets P_VEL back to 0.2000");

  // an overload: the spring pot raised to 1 makes the velocity exceed 10 V
  await setValue("#pot-P_SPRING input.pot", "1");
  await until(`patch.patch.elements.P_SPRING.Pot.setting === 1`, "P_SPRING raised to 1.0000");
  await click("[data-mode=ic]");
  await until(`document.querySelector("[data-mode=ic]").classList.contains("on")`, "IC");
  await click("[data-mode=op]");
  await until(`document.querySelector("#lamp-0").className.includes("lit") || document.querySelector("#lamp-0").className.includes("was")`, "I1's overload lamp lights");
  await until(`document.querySelector("#glamp-0").getAttribute("class").includes("lit") || document.querySelector("#glamp-0").getAttribute("class").includes("was")`, "and its lamp on the diagram");
  await setValue("#pot-P_SPRING input.pot", "0.2");
  await until(`patch.patch.elements.P_SPRING.Pot.setting === 0.2`, "P_SPRING back to 0.2000");

  // a refused pot: the check's diagnostic at the pot and on the diagram
  await setValue("#pot-P_X0 input.pot", "1.5");
  await until(`document.querySelector("#pot-P_X0 .err").textContent.includes("outside [0, 1]")`, "a pot of 1.5 is refused beside the pot");
  await until(`document.querySelector('#graph g[data-id="P_X0"]').classList.contains("bad") && document.querySelector('#graph g[data-id="P_X0"] .errtext') !== null`, "and outlined with its message on the diagram");

  // edit an input gain from the diagram: refused, then accepted
  await click('#graph g[data-id="I1"]');
  await until(`document.querySelector("#editor h3").textContent.startsWith("I1")`, "clicking I1 opens its editor");
  await setValue('#editor [data-field="inputs[1].gain"] input', "5");
  await until(`(() => { const f = document.querySelector('#editor [data-field="inputs[1].gain"]'); return f.classList.contains("bad") && f.textContent.includes("gain 5"); })()`, "a gain of 5 is refused at the input (scaled patches take 1 or 10)");
  await until(`document.querySelector('#graph g[data-id="I1"]').classList.contains("bad")`, "and I1 is outlined on the diagram");
  await setValue('#editor [data-field="inputs[1].gain"] input', "10");
  await until(`!document.querySelector('#graph g[data-id="I1"]').classList.contains("bad") && patch.patch.elements.I1.Integrator.inputs[1].gain === 10`, "gain 10 is accepted and the outline goes");

  // a wire: connect P_DAMP into I2, then disconnect it
  await click('#graph g[data-id="I2"]');
  await until(`document.querySelector("#editor h3").textContent.startsWith("I2")`, "clicking I2 opens its editor");
  const wires = await js(`document.querySelectorAll("#graph path.edge").length`);
  await setValue('#editor [data-field="inputs"] select', "P_DAMP", "input");
  await click('#editor [data-field="inputs"] button');
  await until(`patch.patch.elements.I2.Integrator.inputs.length === 2 && document.querySelectorAll("#graph path.edge").length === ${wires + 1}`, "connecting P_DAMP into I2 adds a wire");
  await click('#editor [data-field="inputs[1].gain"] button');
  await until(`patch.patch.elements.I2.Integrator.inputs.length === 1 && document.querySelectorAll("#graph path.edge").length === ${wires}`, "disconnecting it removes the wire");

  // an IC: I2's IC from nothing, then IC mode shows x = 0
  await setValue('#editor [data-field="ic"] select', "None");
  await until(`patch.patch.elements.I2.Integrator.ic == null`, "I2's IC set to none");
  await click("[data-mode=ic]");
  await until(`trace.t.length > 0 && trace.t[0] === 0 && trace.v[0][0] === 0`, "IC shows the new initial condition (x = 0)");
  await setValue("#pot-P_X0 input.pot", "0.5");
  await until(`patch.patch.elements.P_X0.Pot.setting === 0.5`, "P_X0 set to 0.5000");
  check(readFileSync(patchFile, "utf8") === original, "the file is untouched before Save");

  // Save, and a fresh page shows what was saved
  await click("#save");
  await until(`document.querySelector("#msg").textContent === "saved"`, "Save reports saved");
  const saved = readFileSync(patchFile, "utf8");
  check(saved.includes(`"P_X0": Pot(input: "-REF", setting: 0.5,`), "Save wrote the new pot setting");
  check(saved.includes(`ic: None,`) && !saved.includes(`ic: "P_X0"`), "Save wrote the new IC");
  await open();
  await until(`document.querySelector("#pot-P_X0 input.pot").value === "0.5000" && patch.patch.elements.I2.Integrator.ic == null && !document.querySelector("#file").textContent.endsWith("*")`,
    "reloading the page shows the saved patch");

  // the file changed on disk: Save refuses, the page offers to reload
  writeFileSync(patchFile, saved.replace("Damped harmonic", "Externally edited damped").replace("setting: 0.4000", "setting: 0.3000"));
  await setValue("#pot-P_X0 input.pot", "0.25");
  await until(`patch.patch.elements.P_X0.Pot.setting === 0.25`, "an edit after the file changed on disk");
  await click("#save");
  await until(`document.querySelector("#msg").textContent.includes("changed on disk") && !document.querySelector("#conflict").hidden`, "Save refuses (409) and offers to reload");
  check(readFileSync(patchFile, "utf8").includes("Externally edited"), "the external change is not overwritten");
  await click("#reload-keep");
  await until(`document.querySelector("#conflict").hidden && patch.patch.title.startsWith("Externally") && document.querySelector("#pot-P_DAMP input.pot").value === "0.3000" && document.querySelector("#pot-P_X0 input.pot").value === "0.2500"`,
    "reload keeping the edits: the file's change and this page's edit");
  await click("#save");
  await until(`document.querySelector("#msg").textContent === "saved"`, "and Save writes both");
  const both = readFileSync(patchFile, "utf8");
  check(both.includes("Externally edited") && both.includes(`setting: 0.25,`), "the file has the external change and the page's edit");
  writeFileSync(patchFile, both.replace("Externally edited", "Edited again"));
  await setValue("#pot-P_X0 input.pot", "0.75");
  await until(`patch.patch.elements.P_X0.Pot.setting === 0.75`, "another edit");
  await click("#save");
  await until(`!document.querySelector("#conflict").hidden`, "a second external change: 409 again");
  await click("#reload-discard");
  await until(`patch.patch.title.startsWith("Edited again") && document.querySelector("#pot-P_X0 input.pot").value === "0.2500" && !document.querySelector("#file").textContent.endsWith("*")`,
    "reload discarding the edits shows the file as it is");

  // X–Y
  await click("[data-mode=op]");
  await click("#xy");
  await until(`document.querySelector("#xy").checked && drawnXY !== null && drawnXY[0] === patch.xy[0][0] && drawnXY[1] === patch.xy[0][1]`,
    "X–Y mode draws the patch's pair");
  await click("#xy");
  await until(`drawnXY === null`, "and back to the strip chart");

  if (shot) {
    // the picture for the docs: a fresh run, an element selected
    writeFileSync(patchFile, original);
    await click("#save");
    await click("#reload-discard");
    await until(`patch.patch.title.startsWith("Damped harmonic")`, "the original patch for the screenshot");
    await click("[data-mode=ic]");
    await click("[data-mode=op]");
    await click('#graph g[data-id="I1"]');
    await js(`document.querySelector("#msg").textContent = ""`);
    await until(`trace.t.length > 0 && trace.t[trace.t.length - 1] > 6`, "a run on the scope", 30000);
    const png = await send("Page.captureScreenshot", { format: "png", captureBeyondViewport: false });
    writeFileSync(shot, Buffer.from(png.data, "base64"));
    console.log(`wrote ${shot}`);
  }
}

main()
  .catch((e) => { console.error("FAIL e2e:", e); failed = true; })
  .finally(() => {
    clearTimeout(deadline);
    console.log(`e2e took ${((Date.now() - started) / 1000).toFixed(1)} s`);
    cleanup();
    process.exit(failed ? 1 : 0);
  });
