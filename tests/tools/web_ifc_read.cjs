// Reads an IFC file with web-ifc (the independent reader of the IFC tests) and prints JSON:
// the schema, entity counts per product type, and per product its GlobalId, name, the
// triangles and signed volume of its geometry (web-ifc's own tessellation, openings
// subtracted) and its bounding box; plus every error or warning web-ifc logged.
//   node web_ifc_read.cjs WEB_IFC_DIR FILE.ifc
const fs = require('fs');
const path = require('path');
const [webIfcDir, file] = process.argv.slice(2);
const messages = [];
for (const level of ['log', 'warn', 'error']) {
  const original = console[level];
  console[level] = (...args) => { messages.push(level + ': ' + args.join(' ')); if (level !== 'log') original(...args); };
}
const WebIFC = require(path.join(webIfcDir, 'web-ifc-api-node.js'));
const types = ['IFCPROJECT', 'IFCSITE', 'IFCBUILDING', 'IFCBUILDINGSTOREY', 'IFCSPACE', 'IFCWALL', 'IFCVIRTUALELEMENT',
               'IFCOPENINGELEMENT', 'IFCDOOR', 'IFCWINDOW', 'IFCSLAB', 'IFCCOLUMN', 'IFCFURNITURE', 'IFCRELVOIDSELEMENT', 'IFCRELFILLSELEMENT',
               'IFCRELCONTAINEDINSPATIALSTRUCTURE', 'IFCRELAGGREGATES', 'IFCRELSPACEBOUNDARY', 'IFCPROPERTYSET'];
const productTypes = ['IFCSPACE', 'IFCWALL', 'IFCOPENINGELEMENT', 'IFCDOOR', 'IFCWINDOW', 'IFCSLAB', 'IFCCOLUMN', 'IFCFURNITURE'];

function transform(m, x, y, z) {  // column-major 4 x 4
  return [m[0] * x + m[4] * y + m[8] * z + m[12], m[1] * x + m[5] * y + m[9] * z + m[13], m[2] * x + m[6] * y + m[10] * z + m[14]];
}

(async () => {
  const api = new WebIFC.IfcAPI();
  await api.Init();
  api.SetLogLevel(WebIFC.LogLevel.LOG_LEVEL_WARN);
  const modelID = api.OpenModel(new Uint8Array(fs.readFileSync(file)), { COORDINATE_TO_ORIGIN: false });
  if (modelID < 0) { console.error('web-ifc could not open ' + file); process.exit(2); }
  const out = { schema: api.GetModelSchema(modelID), counts: {}, products: [], messages };
  for (const t of types) out.counts[t] = api.GetLineIDsWithType(modelID, WebIFC[t]).size();
  for (const t of productTypes) {
    const ids = api.GetLineIDsWithType(modelID, WebIFC[t]);
    for (let i = 0; i < ids.size(); ++i) {
      const id = ids.get(i);
      const line = api.GetLine(modelID, id);
      const mesh = api.GetFlatMesh(modelID, id);
      let volume = 0, triangles = 0;
      const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
      for (let g = 0; g < mesh.geometries.size(); ++g) {
        const placed = mesh.geometries.get(g);
        const geometry = api.GetGeometry(modelID, placed.geometryExpressID);
        const v = api.GetVertexArray(geometry.GetVertexData(), geometry.GetVertexDataSize());
        const index = api.GetIndexArray(geometry.GetIndexData(), geometry.GetIndexDataSize());
        const m = placed.flatTransformation;
        const p = (k) => transform(m, v[6 * k], v[6 * k + 1], v[6 * k + 2]);
        for (let k = 0; k + 2 < index.length; k += 3) {
          const a = p(index[k]), b = p(index[k + 1]), c = p(index[k + 2]);
          volume += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])) / 6;
          ++triangles;
          for (const q of [a, b, c]) for (let d = 0; d < 3; ++d) { lo[d] = Math.min(lo[d], q[d]); hi[d] = Math.max(hi[d], q[d]); }
        }
        geometry.delete();
      }
      out.products.push({ type: t, id, global_id: line.GlobalId.value, name: line.Name ? line.Name.value : '',
                          triangles, volume, min: lo, max: hi });
    }
  }
  api.CloseModel(modelID);
  process.stdout.write(JSON.stringify(out) + '\n');
})().catch((e) => { console.error('web-ifc failed: ' + (e && e.stack || e)); process.exit(3); });
