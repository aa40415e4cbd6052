// viewer_data.js decoded (apps/README.md, "viewer.html and viewer_data.js"): each array's
// base64 pieces inflated, the typed arrays built on the inflated bytes.
function fromBase64(b64) {
  if (Uint8Array.fromBase64) return Uint8Array.fromBase64(b64);
  const bin = atob(b64);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; ++i) out[i] = bin.charCodeAt(i);
  return out;
}

// An array of viewer_data.js ({bytes, chunks}: base64 of zlib streams) as an ArrayBuffer.
async function inflate(array) {
  const out = new Uint8Array(array.bytes);
  let at = 0;
  for (let c = 0; c < array.chunks.length; ++c) {
    const stream = new Blob([fromBase64(array.chunks[c])]).stream().pipeThrough(new DecompressionStream('deflate'));
    const piece = new Uint8Array(await new Response(stream).arrayBuffer());
    out.set(piece, at);
    at += piece.length;
    array.chunks[c] = null;  // the text is no longer needed
  }
  if (at !== array.bytes) throw new Error(`viewer_data.js: an array holds ${at} bytes, not ${array.bytes}`);
  return out.buffer;
}

export async function load() {
  const raw = window.flashcovViewerData;
  if (!raw) throw new Error('viewer_data.js is missing or did not load (it must lie beside viewer.html)');
  const a = raw.arrays;
  const names = Object.keys(a);
  const buffers = [];
  for (const n of names) buffers.push(await inflate(a[n]));  // one at a time: faster than all at once
  const bytes = (name) => {
    const i = names.indexOf(name);
    return i < 0 ? null : buffers[i];
  };
  const d = {
    meta: raw.meta,
    vertices: new Float64Array(bytes('vertices')),
    triangles: new Uint32Array(bytes('triangles')),
    wire: new Float32Array(bytes('wire')),
    coverage: new Float64Array(bytes('coverage')),
    cell: new Uint16Array(bytes('cell')),
    k: new Uint16Array(bytes('k')),
    reason: new Uint8Array(bytes('reason')),
  };
  const point = bytes('point');
  d.point = point ? new Uint32Array(point) : null;
  d.drawn = d.triangles.length / 3;
  // The reduced model drawn while the camera moves (absent within its budget).
  const movingSource = bytes('moving_source');
  d.moving = movingSource
    ? {vertices: new Float64Array(bytes('moving_vertices')), triangles: new Uint32Array(bytes('moving_triangles')),
      source: new Uint32Array(movingSource)}
    : null;
  return d;
}
