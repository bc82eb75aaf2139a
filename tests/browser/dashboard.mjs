// dashboard.mjs - open footfall-broker's dashboard in headless Chromium, driven line by line.
//
//   node tests/browser/dashboard.mjs URL SCREENSHOT.png      (what test_dashboard.py runs)
//
// Opens URL (the broker's --http address) and prints one JSON line on stdout each time the page
// shows what the test waits for; reads its orders on stdin, one a line:
//   (at start)    waits until the page has shown a status, then prints
//                 {"event": "shown", "workers": "N", "connections": "M", "updates": K}
//   expect ID T   waits until the element ID's text is T (DEADLINE_MS at most), then prints
//                 "shown" as above, or {"event": "timeout", ...} with what it shows
//   expect-not ID T   the same, until its text is anything but T
//   expect-row ID W...   waits until a row of the table body ID has a cell reading each W
//                 (in any order), then prints "shown", or "timeout" as above
//   done          saves the screenshot and prints {"event": "end", "refused": [...],
//                 "console": [...], "errors": [...]} and exits
// Every request to another origin than the dashboard's is refused and listed, so a page that
// needs anything beyond its broker fails the test instead of fetching it.
import { createInterface } from "node:readline";
import { launchChromium } from "./chromium.mjs";

const DEADLINE_MS = 10000;
const [url, screenshot] = process.argv.slice(2);
const origin = new URL(url).origin;
const seen = { refused: [], console: [], errors: [] };

function say(event) {
    process.stdout.write(JSON.stringify(event) + "\n");
}

async function shown(page) {
    return page.evaluate(() => {
        const text = id => document.getElementById(id).textContent;
        return {
            workers: text("worker-count"),
            connections: text("connection-count"),
            done: text("jobs-done"),
            rate: text("jobs-rate"),
            updates: Number(document.body.dataset.updates || 0),
            live: document.body.dataset.live === "true",
        };
    });
}

async function expectRow(page, id, words) {
    try {
        await page.waitForFunction(
            ([id, words]) => [...document.getElementById(id).rows].some(row => {
                const cells = [...row.cells].map(c => c.textContent);
                return words.every(w => cells.includes(w));
            }),
            [id, words], { timeout: DEADLINE_MS, polling: 50 });
        say({ event: "shown", ...(await shown(page)) });
    } catch (error) {
        say({ event: "timeout", id, words, ...(await shown(page)), why: String(error) });
    }
}

async function expectText(page, id, text, equal) {
    try {
        await page.waitForFunction(
            ([id, text, equal]) => (document.getElementById(id).textContent === text) === equal,
            [id, text, equal], { timeout: DEADLINE_MS, polling: 50 });
        say({ event: "shown", ...(await shown(page)) });
    } catch (error) {
        say({ event: "timeout", id, text, equal, ...(await shown(page)), why: String(error) });
    }
}

const browser = await launchChromium();
try {
    const page = await browser.context.newPage();
    await page.route("**/*", route => {
        if (new URL(route.request().url()).origin === origin)
            return route.continue();
        seen.refused.push(route.request().url());
        return route.abort("blockedbyclient");
    });
    page.on("console", message => {
        if (message.type() === "error" || message.type() === "warning")
            seen.console.push(`${message.type()}: ${message.text()}`);
    });
    page.on("pageerror", error => seen.errors.push(String(error)));
    await page.goto(url, { waitUntil: "load", timeout: DEADLINE_MS });
    await page.waitForFunction(() => document.body.dataset.live === "true", null,
                               { timeout: DEADLINE_MS });
    say({ event: "shown", ...(await shown(page)) });
    for await (const line of createInterface({ input: process.stdin })) {
        const [order, id, ...text] = line.trim().split(/\s+/);
        if (order === "expect" || order === "expect-not") {
            await expectText(page, id, text.join(" "), order === "expect");
        } else if (order === "expect-row") {
            await expectRow(page, id, text);
        } else if (order === "done") {
            await page.screenshot({ path: screenshot, fullPage: true });
            break;
        }
    }
} catch (error) {
    seen.errors.push(`dashboard.mjs: ${error}`);
} finally {
    say({ event: "end", ...seen });
    await browser.close();
}
// stdin's reader would keep node waiting for more orders.
process.exit(seen.errors.length ? 1 : 0);
