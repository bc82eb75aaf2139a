// preview.mjs - open `footfall preview` pages in headless Chromium and report what they show.
//
//   node tests/browser/preview.mjs check SPEC.json      (what test_preview.py runs)
//   node tests/browser/preview.mjs screenshot PAGE.html OUT.png [FRAME]
//
// check: SPEC is {"pages": [{"html": path, "frames": [f, ...], "screenshot": path|null,
// "play": false to skip the play check, "fromFile": true to open it as a file:// URL}]};
// prints one JSON object {"pages": [result, ...]} on stdout. Each page is served
// from http://footfall.invalid/ by the test itself (context.route): every other
// request the page makes is refused and listed in the result, so a page that
// needs anything beyond itself fails the test instead of fetching it. For every
// frame the scrubber is set as a user would (fill on the <input type=range>, which
// sends its input event), and the feet (their positions and their soles' heel and
// toe, the legs' joints and the upper body's sticks) are read back through
// window.footfall; the swing arcs and the landing soles as drawn once. The "legs"
// and "upper body" check boxes, where the page shows them, are each turned off
// and on again (the legs or the upper body hidden, then shown).
//
// screenshot: the image in the README (docs/preview.md says how it is made).
import { readFileSync } from "node:fs";
import { pathToFileURL } from "node:url";
import { launchChromium } from "./chromium.mjs";

const ORIGIN = "http://footfall.invalid";
const DEADLINE_MS = 30000; // for a page to load and draw its first frames
const PLAY_DEADLINE_MS = 15000; // for a playing page to move on (software WebGL, pages side by side)

// fromFile: open it as a file:// URL, as someone double-clicking it would
// (every other request is still refused and listed)
async function openPage(context, html, viewport, fromFile = false) {
    const body = readFileSync(html);
    const url = fromFile ? pathToFileURL(html).href : `${ORIGIN}/walk.html`;
    const seen = { requests: [], refused: [], console: [], errors: [], driverNotes: 0 };
    const page = await context.newPage();
    if (viewport)
        await page.setViewportSize(viewport);
    await page.route("**/*", route => {
        if (route.request().url() === url)
            return route.fulfill({ status: 200, contentType: "text/html; charset=utf-8", body });
        seen.refused.push(route.request().url());
        return route.abort("blockedbyclient");
    });
    page.on("request", request => seen.requests.push(request.url()));
    page.on("console", message => {
        if (message.type() !== "error" && message.type() !== "warning")
            return;
        // Headless Chromium's software compositor reads every WebGL frame back
        // (glReadPixels), and the software GL driver says that stalls, as a
        // console warning of the first page to draw: that is the test
        // browser's display path, not the page. Every other warning counts.
        if (message.type() === "warning" && /^\[\.WebGL-[0-9a-fx]+\]GL Driver Message \(OpenGL, Performance, [A-Z_]+, High\): GPU stall due to ReadPixels/.test(message.text())) {
            seen.driverNotes++;
            return;
        }
        seen.console.push(`${message.type()}: ${message.text()}`);
    });
    page.on("pageerror", error => seen.errors.push(String(error)));
    await page.goto(url, { waitUntil: "load", timeout: DEADLINE_MS });
    await page.waitForFunction(() => window.footfall && window.footfall.framesRendered() >= 1,
        null, { timeout: DEADLINE_MS });
    return { page, seen };
}

// How much of the canvas is not the background: the terrain and the walk were drawn.
async function drawnFraction(page) {
    return page.evaluate(() => {
        const source = document.getElementById("view");
        const copy = document.createElement("canvas");
        copy.width = 320;
        copy.height = 200;
        const g = copy.getContext("2d");
        g.drawImage(source, 0, 0, copy.width, copy.height);
        const pixels = g.getImageData(0, 0, copy.width, copy.height).data;
        let drawn = 0;
        for (let i = 0; i < pixels.length; i += 4) {
            // the background is 0x15171c
            const d = Math.abs(pixels[i] - 0x15) + Math.abs(pixels[i + 1] - 0x17) + Math.abs(pixels[i + 2] - 0x1c);
            if (d > 24)
                drawn++;
        }
        return drawn / (pixels.length / 4);
    });
}

// Wait until the page has run count animation frames (where playing advances).
function animationFrames(page, count) {
    return page.evaluate(n => new Promise(resolve => {
        const next = left => (left ? requestAnimationFrame(() => next(left - 1)) : resolve());
        next(n);
    }), count);
}

async function setScrubber(page, frame) {
    await page.locator("#scrubber").fill(String(frame));
    return page.evaluate(() => ({
        frame: window.footfall.frame(),
        shown: document.getElementById("frame").value,
        playing: window.footfall.playing(),
        feet: window.footfall.footPositions(),
        body: window.footfall.bodyPosition(),
        soles: window.footfall.footSoles(),
        // "missing": a page from before the legs (the upper body) were drawn
        legs: window.footfall.legs ? window.footfall.legs() : "missing",
        upper: window.footfall.upperBody ? window.footfall.upperBody() : "missing",
    }));
}

// A check box ("legs", "upper"), as the page shows it (null: no such control).
function boxControl(page, id) {
    return page.evaluate(name => {
        const box = document.getElementById(name);
        return box && { checked: box.checked, hidden: box.parentElement.hidden, disabled: box.disabled };
    }, id);
}

// Turn the legs off and on again with their check box, as a user would: each
// time whether they are shown, whether the page drew again, and (a page with
// knee targets) whether the targets' lines to the knees are drawn.
async function checkLegsToggle(page) {
    const states = [];
    for (let k = 0; k < 2; k++) {
        const rendered = await page.evaluate(() => window.footfall.framesRendered());
        await page.locator("#legs").click();
        await animationFrames(page, 2);
        states.push(await page.evaluate(r => {
            const upper = window.footfall.upperBody ? window.footfall.upperBody() : null;
            return {
                checked: document.getElementById("legs").checked,
                shown: window.footfall.legs().shown,
                redrawn: window.footfall.framesRendered() > r,
                kneeLines: upper ? Object.values(upper.knees).map(k => k.knee !== null) : null,
            };
        }, rendered));
    }
    return states;
}

// The same for the upper body's check box.
async function checkUpperToggle(page) {
    const states = [];
    for (let k = 0; k < 2; k++) {
        const rendered = await page.evaluate(() => window.footfall.framesRendered());
        await page.locator("#upper").click();
        await animationFrames(page, 2);
        states.push(await page.evaluate(r => ({
            checked: document.getElementById("upper").checked,
            shown: window.footfall.upperBody().shown,
            legsShown: window.footfall.legs() ? window.footfall.legs().shown : null,
            redrawn: window.footfall.framesRendered() > r,
        }), rendered));
    }
    return states;
}

// Play for a moment: the frame must move on its own, then Pause must stop it.
async function checkPlay(page) {
    const before = await page.evaluate(() => window.footfall.frame());
    await page.locator("#play").click();
    await page.waitForFunction(f => window.footfall.frame() !== f, before, { timeout: PLAY_DEADLINE_MS });
    await page.locator("#play").click();
    const paused = await page.evaluate(() => window.footfall.frame());
    await animationFrames(page, 3);
    const after = await page.evaluate(() => window.footfall.frame());
    // waitForFunction above throws when the frame never moved
    return { moved: true, stopped: paused === after };
}

async function checkPage(context, spec) {
    const opened = Date.now();
    // software WebGL draws a small page faster; the screenshot's is the browser's size
    const { page, seen } = await openPage(context, spec.html, spec.screenshot ? null : { width: 480, height: 320 },
        spec.fromFile === true);
    process.stderr.write(`${spec.html}: drawn in ${Date.now() - opened} ms\n`);
    const facts = await page.evaluate(() => ({
        url: location.href,
        title: document.title,
        frameRange: window.footfall.frameRange,
        samples: window.footfall.samples,
        note: document.getElementById("note").textContent,
        legend: [...document.querySelectorAll("#legend li")].map(li => li.textContent),
        scrubber: { min: document.getElementById("scrubber").min, max: document.getElementById("scrubber").max,
                    type: document.getElementById("scrubber").type },
        playingAtLoad: window.footfall.playing(),
        playDisabled: document.getElementById("play").disabled,
        frozen: Object.isFrozen(window.footfall),
        injected: window.injected ?? null,
        how: document.getElementById("how").textContent,
        arcs: window.footfall.swingArcs(),
        landings: window.footfall.landingSoles(),
        landingLift: window.footfall.landingLift,
        legColours: window.footfall.legColours ?? null,
        footColours: window.footfall.footColours ?? null,
        legendColours: [...document.querySelectorAll("#legend li span")].map(s => s.style.background),
        upperColours: window.footfall.upperColours ?? null,
    }));
    facts.legsControl = await boxControl(page, "legs");
    facts.upperControl = await boxControl(page, "upper");
    const frames = [];
    const t0 = Date.now();
    for (const frame of spec.frames)
        frames.push({ asked: frame, ...(await setScrubber(page, frame)) });
    process.stderr.write(`${spec.html}: ${frames.length} frames in ${Date.now() - t0} ms\n`);
    let t1 = Date.now();
    // the hook clamps to the walk's frames, and says where it went
    const clamped = await page.evaluate(() => [window.footfall.setFrame(-1e9), window.footfall.setFrame(1e9)]);
    const legsToggle = facts.legsControl && !facts.legsControl.hidden ? await checkLegsToggle(page) : null;
    const upperToggle = facts.upperControl && !facts.upperControl.hidden ? await checkUpperToggle(page) : null;
    const play = spec.play === false ? null : await checkPlay(page);
    process.stderr.write(`play ${Date.now() - t1} ms\n`);
    let drawn = null;
    if (spec.screenshot) {
        await setScrubber(page, Math.min(spec.screenshotFrame ?? facts.frameRange[0], facts.frameRange[1]));
        await animationFrames(page, 2);
        await page.screenshot({ path: spec.screenshot });
        drawn = await drawnFraction(page);
    }
    await page.close();
    return { ...facts, frames, clamped, legsToggle, upperToggle, play, drawn, ...seen };
}

async function check(specPath) {
    const spec = JSON.parse(readFileSync(specPath, "utf8"));
    const launched = Date.now();
    const browser = await launchChromium();
    process.stderr.write(`chromium started in ${Date.now() - launched} ms\n`);
    try {
        // the pages side by side, each in its own tab
        const pages = await Promise.all(spec.pages.map(one => checkPage(browser.context, one)));
        process.stdout.write(JSON.stringify({ pages }) + "\n");
    } finally {
        await browser.close();
    }
}

async function screenshot(html, out, frame) {
    const browser = await launchChromium();
    try {
        const { page, seen } = await openPage(browser.context, html);
        const range = await page.evaluate(() => window.footfall.frameRange);
        const at = frame === undefined ? (range[0] + range[1]) / 2 : Number(frame);
        await setScrubber(page, at);
        await animationFrames(page, 2);
        const said = { ...seen, console: [...seen.console] };
        if (said.refused.length || said.errors.length || said.console.length)
            throw new Error(`the page was not clean: ${JSON.stringify(said)}`);
        await page.screenshot({ path: out });
    } finally {
        await browser.close();
    }
}

const [command, ...args] = process.argv.slice(2);
if (command === "check" && args.length === 1)
    await check(args[0]);
else if (command === "screenshot" && (args.length === 2 || args.length === 3))
    await screenshot(args[0], args[1], args[2]);
else {
    process.stderr.write("usage: node tests/browser/preview.mjs check SPEC.json\n" +
        "       node tests/browser/preview.mjs screenshot PAGE.html OUT.png [FRAME]\n");
    process.exit(64);
}
