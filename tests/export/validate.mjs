// Validate glTF files with the Khronos glTF validator (gltf-validator from npm,
// installed by `make deps` in tests/browser/node_modules) and print one JSON
// object: {"FILE": {"errors": N, "warnings": N, "infos": N, "hints": N,
// "messages": [...]}, ...}. Every file is read whole; nothing outside it is
// loaded (an external URI is itself an error for these files: they embed
// their buffer).
//
//   node tests/export/validate.mjs FILE.gltf FILE.glb ...
import { readFile } from "node:fs/promises";
import { createRequire } from "node:module";
import { fileURLToPath } from "node:url";
import path from "node:path";

const here = path.dirname(fileURLToPath(import.meta.url));
const require = createRequire(path.join(here, "..", "browser", "package.json"));
const validator = require("gltf-validator");

const results = {};
for (const file of process.argv.slice(2)) {
    const bytes = new Uint8Array(await readFile(file));
    const report = await validator.validateBytes(bytes, {
        uri: path.basename(file),
        maxIssues: 100,
        externalResourceFunction: (uri) =>
            Promise.reject(new Error(`external resource asked for: ${uri}`)),
    });
    const issues = report.issues;
    results[file] = {
        errors: issues.numErrors,
        warnings: issues.numWarnings,
        infos: issues.numInfos,
        hints: issues.numHints,
        messages: issues.messages.map((m) => `${m.severity} ${m.code} ${m.pointer || ""}: ${m.message}`),
        info: report.info,
    };
}
process.stdout.write(JSON.stringify(results, null, 1) + "\n");
