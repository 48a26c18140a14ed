// Writes the JSON Schemas of the Foxglove messages `vantage serve` publishes, taken from the
// pinned @foxglove/schemas package: `node hosts/serve/schemas/export-foxglove.mjs`.
// The serve Node test checks that the committed copies still equal the package's.
import { createRequire } from "node:module";
import { writeFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const require = createRequire(import.meta.url);
const schemas = require("@foxglove/schemas/jsonschema");
const here = dirname(fileURLToPath(import.meta.url));
for (const name of ["SceneUpdate", "FrameTransforms"]) {
  writeFileSync(join(here, "foxglove", `${name}.json`), JSON.stringify(schemas[name], null, 2) + "\n");
}
