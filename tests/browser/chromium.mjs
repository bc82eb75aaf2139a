// chromium.mjs - Debian's chromium, headless, driven by playwright-core.
//
// Playwright's own browser download is not used (and cannot run here): the
// tests launch /usr/bin/chromium (make deps installs it) with a fresh profile
// and with everything that would reach the network off, so a page that asks
// for anything beyond what it carries fails the test instead of fetching it.
import { chromium } from "playwright-core";
import { mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

export const CHROMIUM = process.env.FF_CHROMIUM || "/usr/bin/chromium";

// Launch a browser; returns {browser, close}. close() also removes the profile.
export async function launchChromium() {
    const profile = mkdtempSync(join(tmpdir(), "ff-chromium-"));
    const context = await chromium.launchPersistentContext(profile, {
        executablePath: CHROMIUM,
        headless: true,
        args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
               "--disable-background-networking", "--disable-component-update", "--disable-sync",
               "--use-gl=swiftshader", "--enable-unsafe-swiftshader"],
        viewport: { width: 1280, height: 800 },
        timeout: 60000,
    });
    return {
        context,
        close: async () => {
            await context.close();
            rmSync(profile, { recursive: true, force: true });
        },
    };
}
