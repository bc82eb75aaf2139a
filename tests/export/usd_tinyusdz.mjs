// usd_tinyusdz.mjs - .usda files read by TinyUSDZ, a USD reader that is not ours.
//
//   node tests/export/usd_tinyusdz.mjs FILE.usda... > report.json
//
// Debian's Blender is built without USD and OpenUSD is not packaged for
// Debian 12, so the independent USD reader here is TinyUSDZ (Syoyo Fujita's
// C++ implementation, from the npm registry as WebAssembly). Its build runs
// only in a browser, so this serves its files and each .usda from loopback to
// headless Chromium (tests/browser/chromium.mjs) and asks it to load each
// file as a stage and give back the prim tree with every node's local
// matrix. TinyUSDZ evaluates a stage at the default time, which for an
// attribute with only time samples is its earliest sample.
//
// Prints {"FILE": {"ok": bool, "error": "...", "root": {primName, nodeType,
// localMatrix, children: [...]}}} and exits 0 when Chromium ran, whatever the
// files held (the test judges them).
import { readFileSync } from "node:fs";
import http from "node:http";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";
import { launchChromium } from "../browser/chromium.mjs";

const HERE = dirname(fileURLToPath(import.meta.url));
const TINYUSDZ = join(HERE, "..", "browser", "node_modules", "tinyusdz");
const files = process.argv.slice(2);

const page = `<!doctype html><meta charset="utf-8"><title>tinyusdz</title>
<script type="module">
import init from "/tinyusdz/tinyusdz.js";
const wasm = await (await fetch("/tinyusdz/tinyusdz.wasm")).arrayBuffer();
const usd = await init({ wasmBinary: wasm });
window.readUsd = async (index) => {
    const bytes = new Uint8Array(await (await fetch("/file/" + index)).arrayBuffer());
    const loader = new usd.TinyUSDZLoaderNative();
    const ok = loader.loadFromBinary(bytes, "walk.usda");
    const result = { ok: !!ok, error: ok ? "" : String(loader.error()) };
    if (ok)
        result.root = loader.getDefaultRootNode();
    loader.delete();
    return JSON.stringify(result);
};
window.ready = true;
</script>`;

const types = { ".js": "text/javascript", ".wasm": "application/wasm" };
const server = http.createServer((request, response) => {
    const url = request.url.split("?")[0];
    let body = null, type = "text/html";
    if (url === "/")
        body = page;
    else if (url.startsWith("/tinyusdz/") && /^[a-z.]+$/.test(url.slice(10))) {
        body = readFileSync(join(TINYUSDZ, url.slice(10)));
        type = types[url.slice(url.lastIndexOf("."))] || "application/octet-stream";
    } else if (url.startsWith("/file/") && files[Number(url.slice(6))] !== undefined) {
        body = readFileSync(files[Number(url.slice(6))]);
        type = "application/octet-stream";
    }
    response.writeHead(body === null ? 404 : 200, { "content-type": type });
    response.end(body === null ? "" : body);
});
await new Promise((resolve) => server.listen(0, "127.0.0.1", resolve));
const { context, close } = await launchChromium();
try {
    const tab = await context.newPage();
    const errors = [];
    tab.on("pageerror", (error) => errors.push(String(error)));
    await tab.goto(`http://127.0.0.1:${server.address().port}/`);
    await tab.waitForFunction(() => window.ready === true, null, { timeout: 30000 })
        .catch(() => { throw new Error(`TinyUSDZ did not start: ${errors.join("; ")}`); });
    const report = {};
    for (let i = 0; i < files.length; i++)
        report[files[i]] = JSON.parse(await tab.evaluate((index) => window.readUsd(index), i));
    process.stdout.write(JSON.stringify(report));
} finally {
    await close();
    server.close();
}
