/*
 * Reads the PNG files partfit writes (8-bit gray, RGB or RGBA, not interlaced) into RGBA bytes,
 * so that Node sees exactly the pixels the native tool read from the same file. Node has zlib
 * but no image decoder.
 */
'use strict';
const fs = require('fs');
const zlib = require('zlib');

const CHANNELS = {0: 1, 2: 3, 6: 4}; // colour type -> samples a pixel

function paeth(a, b, c) {
  const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
  return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

function readPng(file) {
  const buf = fs.readFileSync(file);
  if (buf.readUInt32BE(0) !== 0x89504e47 || buf.readUInt32BE(4) !== 0x0d0a1a0a) {
    throw new Error(`${file}: not a PNG file`);
  }
  let width = 0, height = 0, depth = 0, type = -1, interlace = 0;
  const idat = [];
  for (let pos = 8; pos + 8 <= buf.length;) {
    const len = buf.readUInt32BE(pos), kind = buf.toString('latin1', pos + 4, pos + 8);
    const body = buf.subarray(pos + 8, pos + 8 + len);
    if (kind === 'IHDR') {
      width = body.readUInt32BE(0);
      height = body.readUInt32BE(4);
      depth = body[8];
      type = body[9];
      interlace = body[12];
    } else if (kind === 'IDAT') idat.push(body);
    else if (kind === 'IEND') break;
    pos += 12 + len;
  }
  const n = CHANNELS[type];
  if (depth !== 8 || !n || interlace !== 0) {
    throw new Error(`${file}: only 8-bit gray, RGB or RGBA PNGs without interlacing are read here`);
  }
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const rowBytes = width * n;
  if (raw.length < height * (rowBytes + 1)) throw new Error(`${file}: truncated image data`);
  const rows = Buffer.alloc(height * rowBytes);
  for (let y = 0; y < height; y++) {
    const filter = raw[y * (rowBytes + 1)];
    const src = raw.subarray(y * (rowBytes + 1) + 1, (y + 1) * (rowBytes + 1));
    const out = rows.subarray(y * rowBytes, (y + 1) * rowBytes);
    const up = y > 0 ? rows.subarray((y - 1) * rowBytes, y * rowBytes) : null;
    for (let i = 0; i < rowBytes; i++) {
      const a = i >= n ? out[i - n] : 0, b = up ? up[i] : 0, c = up && i >= n ? up[i - n] : 0;
      let v = src[i];
      if (filter === 1) v += a;
      else if (filter === 2) v += b;
      else if (filter === 3) v += (a + b) >> 1;
      else if (filter === 4) v += paeth(a, b, c);
      else if (filter !== 0) throw new Error(`${file}: bad filter ${filter}`);
      out[i] = v & 255;
    }
  }
  const data = new Uint8ClampedArray(width * height * 4);
  for (let p = 0; p < width * height; p++) {
    for (let c = 0; c < 3; c++) data[4 * p + c] = rows[p * n + (n >= 3 ? c : 0)];
    data[4 * p + 3] = n === 4 ? rows[p * n + 3] : 255;
  }
  return {width, height, data};
}

module.exports = {readPng};
