// Screenshots Lichtblick (its web build, served on localhost) showing a deburr recording or
// live view: opens URL in headless Chromium (Playwright), waits for the data, optionally plays
// PLAY_MS of it (the 3D scene gets the block, sent once a second, after a seek), then shoots.
// usage: [WAIT_MS=20000] [PLAY_MS=0] node shot.js URL OUT.png
const { chromium } = require("playwright-core");
const fs = require("fs");
(async () => {
  const [url, out] = process.argv.slice(2);
  const userDataDir = fs.mkdtempSync("/tmp/lb-profile-");
  const ctx = await chromium.launchPersistentContext(userDataDir, {
    executablePath: "/usr/bin/chromium",
    headless: true,
    viewport: { width: 1600, height: 900 },
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
      "--disable-background-networking", "--disable-component-update", "--disable-sync",
      "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
  });
  const page = ctx.pages()[0] ?? (await ctx.newPage());
  page.on("console", (m) => {
    if (m.type() === "error") console.log("console error", m.text().slice(0, 300));
  });
  page.on("pageerror", (e) => console.log("pageerror", String(e).slice(0, 300)));
  await page.goto(url, { waitUntil: "load" });
  await page.waitForTimeout(Number(process.env.WAIT_MS ?? 20000));
  // The left sidebar (panel settings) closed: Lichtblick's "[" shortcut.
  await page.mouse.click(800, 450);
  await page.keyboard.press("BracketLeft");
  await page.waitForTimeout(1000);
  const playMs = Number(process.env.PLAY_MS ?? 0);
  if (playMs > 0) {
    const play = page.locator('[data-testid="play-button"], button[title="Play"]').first();
    if ((await play.count()) === 0) throw new Error("no play button");
    await play.click();
    await page.waitForTimeout(playMs);
    await play.click();
    await page.waitForTimeout(3000);
  }
  await page.screenshot({ path: out });
  await ctx.close();
})();
