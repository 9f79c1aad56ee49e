// What the browser tests and the review benchmark share: Debian's chromium through
// playwright-core (from web/ui/node_modules, never a downloaded browser), a `pipeslam serve` on
// a free port, and a check that prints what it verified.
import {spawn} from 'node:child_process';
import {join, dirname} from 'node:path';
import {fileURLToPath} from 'node:url';
import {createRequire} from 'node:module';

export const uiDir = join(dirname(fileURLToPath(import.meta.url)), '../../web/ui');

export function playwrightChromium() {
  try {
    return createRequire(join(uiDir, 'package.json'))('playwright-core').chromium;
  } catch (e) {
    console.error(`playwright-core is not installed in ${uiDir}/node_modules: run "npm ci" there (setup.sh does)`);
    process.exit(1);
  }
}

export function check(condition, what) {
  if (!condition) throw new Error('check failed: ' + what);
  console.log('ok:', what);
}

// `pipeslam serve --port 0 ARGS...`: resolves to {server, url} once it prints its address.
export function startServer(binary, args) {
  const server = spawn(binary, ['serve', '--port', '0', ...args], {stdio: ['ignore', 'pipe', 'inherit']});
  return new Promise((resolve, reject) => {
    let out = '';
    const timer = setTimeout(() => reject(new Error('server did not start: ' + out)), 20000);
    server.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/http:\/\/127\.0\.0\.1:(\d+)\//);
      if (m) { clearTimeout(timer); resolve({server, url: m[0]}); }
    });
    server.on('exit', (code) => reject(new Error(`server exited with ${code}: ${out}`)));
  });
}

// Debian's chromium with WebGL through SwiftShader (no GPU, no display).
export function launchChromium(chromium) {
  return chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--disable-gpu',
           '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
}
