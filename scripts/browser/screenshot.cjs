// Opens a page in headless Chromium, waits, and takes a screenshot; prints what the page
// loaded as one JSON line: the page's HTTP status, how many WebAssembly files came back
// 200, how many requests went to GRPC_PORT (the Rerun server the viewer reads the
// recording from), and the console's errors.
//   node screenshot.cjs URL OUT.png WAIT_SECS GRPC_PORT
const { chromium } = require('playwright-core');

async function main() {
  const [url, out, waitSecs, grpcPort] = process.argv.slice(2);
  const browser = await chromium.launch({
    executablePath: '/usr/bin/chromium',
    headless: true,
    // The machine's network is closed: no background connections. WebGL through
    // SwiftShader, as there is no GPU.
    args: ['--no-sandbox', '--no-first-run', '--disable-background-networking', '--disable-component-update',
           '--disable-sync', '--disable-quic', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
           '--ignore-gpu-blocklist'],
  });
  const page = await browser.newPage({ viewport: { width: 1600, height: 900 } });
  let wasm = 0, grpc = 0;
  const errors = [];
  page.on('response', r => { if (r.url().endsWith('.wasm') && r.status() === 200) wasm += 1; });
  page.on('request', r => { if (new URL(r.url()).port === grpcPort) grpc += 1; });
  page.on('console', m => { if (m.type() === 'error') errors.push(m.text().slice(0, 300)); });
  // Generous timeouts: on 2 busy cores (the test suite runs other tests beside this one)
  // the software rasteriser may take tens of seconds for a frame.
  const response = await page.goto(url, { waitUntil: 'load', timeout: 180000 });
  await page.waitForTimeout(Number(waitSecs) * 1000);
  await page.screenshot({ path: out, timeout: 300000 });
  console.log(JSON.stringify({ status: response ? response.status() : 0, wasm, grpc, errors: errors.slice(0, 10) }));
  await browser.close();
}

main().catch(e => { console.error(e); process.exit(1); });
