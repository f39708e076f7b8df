// An independent E57 reader for the tests: web-e57 (the e57 Rust crate compiled to
// WebAssembly, from the npm registry) converts FILE to XYZ text on stdout.
//   node --experimental-wasm-modules web_e57_xyz.mjs WEB_E57_DIR FILE
import { readFileSync } from "fs";
import { pathToFileURL } from "url";
import { join } from "path";

const [dir, file] = process.argv.slice(2);
if (!dir || !file) {
  console.error("usage: web_e57_xyz.mjs WEB_E57_DIR FILE");
  process.exit(2);
}
const { convertE57 } = await import(pathToFileURL(join(dir, "e57.js")).href);
try {
  process.stdout.write(convertE57(new Uint8Array(readFileSync(file)), "XYZ"));
} catch (e) {
  console.error(`web-e57 rejects ${file}: ${e}`);
  process.exit(1);
}
