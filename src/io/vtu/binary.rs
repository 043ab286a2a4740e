//! The binary data of `.vtu` files, as ParaView and meshio write them by default:
//! `format="binary"` (base64 inside the `<DataArray>`) and `format="appended"` (raw bytes or
//! base64 after the underscore of `<AppendedData>`, at each array's `offset`). Every array's
//! bytes follow a header of `header_type` integers (UInt32 unless the file says UInt64):
//! uncompressed, one count of bytes; with `compressor="vtkZLibDataCompressor"`, the number
//! of blocks, the uncompressed block size, the last block's size (0: a full block) and each
//! block's compressed size, then the zlib streams. Inline base64 encodes the header on its
//! own (VTK, meshio with compression) or together with the data (meshio without); both are
//! read.

use base64::engine::general_purpose::STANDARD;
use base64::Engine as _;
use std::io::Read;

/// How a file's binary blocks are laid out (attributes of `<VTKFile>`).
#[derive(Debug, Clone, Copy, Default)]
pub struct Layout {
    pub header64: bool,
    pub big_endian: bool,
    pub zlib: bool,
}

impl Layout {
    fn header_bytes(&self) -> usize {
        if self.header64 {
            8
        } else {
            4
        }
    }

    fn uint(&self, b: &[u8], i: usize) -> Result<u64, String> {
        let hs = self.header_bytes();
        let s = b.get(i * hs..(i + 1) * hs).ok_or("the data ends inside its header")?;
        let mut v = [0u8; 8];
        if self.big_endian {
            v[8 - hs..].copy_from_slice(s);
            Ok(u64::from_be_bytes(v))
        } else {
            v[..hs].copy_from_slice(s);
            Ok(u64::from_le_bytes(v))
        }
    }

    /// Header length in bytes, from enough of its start (three integers when compressed).
    fn header_len(&self, start: &[u8]) -> Result<usize, String> {
        Ok(if self.zlib { (3 + self.uint(start, 0)? as usize) * self.header_bytes() } else { self.header_bytes() })
    }

    /// Bytes of payload that follow a complete header.
    fn payload_len(&self, header: &[u8]) -> Result<usize, String> {
        if !self.zlib {
            return Ok(self.uint(header, 0)? as usize);
        }
        let blocks = self.uint(header, 0)? as usize;
        (0..blocks).map(|k| self.uint(header, 3 + k).map(|s| s as usize)).sum()
    }

    /// The array's bytes from its header and payload (inflating zlib blocks).
    fn unpack(&self, header: &[u8], payload: &[u8]) -> Result<Vec<u8>, String> {
        if !self.zlib {
            let n = self.uint(header, 0)? as usize;
            return payload
                .get(..n)
                .map(|d| d.to_vec())
                .ok_or_else(|| format!("the header promises {n} bytes, {} follow", payload.len()));
        }
        let blocks = self.uint(header, 0)? as usize;
        let (block, last) = (self.uint(header, 1)? as usize, self.uint(header, 2)? as usize);
        let mut out = Vec::with_capacity(blocks * block);
        let mut at = 0usize;
        for k in 0..blocks {
            let size = self.uint(header, 3 + k)? as usize;
            let z = payload.get(at..at + size).ok_or("a compressed block runs past the data")?;
            let want = if k + 1 == blocks && last != 0 { last } else { block };
            let before = out.len();
            flate2::read::ZlibDecoder::new(z)
                .read_to_end(&mut out)
                .map_err(|e| format!("block {k} does not inflate: {e}"))?;
            if out.len() - before != want {
                return Err(format!("block {k} inflates to {} bytes, the header says {want}", out.len() - before));
            }
            at += size;
        }
        Ok(out)
    }
}

/// One array's bytes from raw appended data starting at its header.
pub fn raw(data: &[u8], layout: Layout) -> Result<Vec<u8>, String> {
    let hl = layout.header_len(data)?;
    let header = data.get(..hl).ok_or("the data ends inside its header")?;
    let n = layout.payload_len(header)?;
    let payload =
        data.get(hl..hl + n).ok_or_else(|| format!("the header promises {n} bytes, {} follow", data.len() - hl))?;
    layout.unpack(header, payload)
}

fn decode(text: &[u8]) -> Result<Vec<u8>, String> {
    STANDARD.decode(text).map_err(|e| format!("invalid base64: {e}"))
}

/// Base64 characters that encode `n` bytes (with padding).
fn chars_for(n: usize) -> usize {
    n.div_ceil(3) * 4
}

/// One array's bytes from base64 text starting at its header (inline binary: the array's
/// text with white space removed; appended base64: the section from its offset).
pub fn base64(text: &[u8], layout: Layout) -> Result<Vec<u8>, String> {
    // The header's first integer (three when compressed) decodes from its first characters
    // however the header was encoded: they are whole base64 groups either way.
    let first = if layout.zlib { 3 } else { 1 } * layout.header_bytes();
    let probe = decode(text.get(..chars_for(first)).ok_or("the data ends inside its header")?)?;
    let hl = layout.header_len(&probe)?;
    let hc = chars_for(hl);
    // Encoded on its own, a header whose length is not a multiple of 3 ends in padding.
    let alone = hl % 3 == 0 || text.get(hc - 1) == Some(&b'=');
    if alone {
        let header = decode(text.get(..hc).ok_or("the data ends inside its header")?)?;
        let n = layout.payload_len(&header)?;
        let payload = decode(text.get(hc..hc + chars_for(n)).ok_or("the base64 data ends early")?)?;
        layout.unpack(&header, &payload)
    } else {
        let head = decode(text.get(..chars_for(hl)).ok_or("the data ends inside its header")?)?;
        let n = layout.payload_len(&head[..hl.min(head.len())])?;
        let all = decode(text.get(..chars_for(hl + n)).ok_or("the base64 data ends early")?)?;
        layout.unpack(&all[..hl], &all[hl..])
    }
}

/// Numbers of VTK type `ty` from an array's bytes, as `f64` (integers up to 2^53 exact).
pub fn values(bytes: &[u8], ty: &str, layout: Layout) -> Result<Vec<f64>, String> {
    let size = match ty {
        "Int8" | "UInt8" | "Char" | "UnsignedChar" => 1,
        "Int16" | "UInt16" | "Short" | "UnsignedShort" => 2,
        "Int32" | "UInt32" | "Int" | "UnsignedInt" | "Float32" => 4,
        "Int64" | "UInt64" | "Long" | "UnsignedLong" | "IdType" | "Float64" => 8,
        _ => return Err(format!("type=\"{ty}\" is not a number type")),
    };
    if bytes.len() % size != 0 {
        return Err(format!("{} bytes are not a whole number of {ty} values", bytes.len()));
    }
    let word = |c: &[u8]| {
        let mut v = [0u8; 8];
        if layout.big_endian {
            v[8 - size..].copy_from_slice(c);
            u64::from_be_bytes(v)
        } else {
            v[..size].copy_from_slice(c);
            u64::from_le_bytes(v)
        }
    };
    // Sign-extend a `size`-byte two's complement integer.
    let signed = |w: u64| ((w << (64 - 8 * size)) as i64 >> (64 - 8 * size)) as f64;
    Ok(bytes
        .chunks_exact(size)
        .map(|c| {
            let w = word(c);
            match ty {
                "Float64" => f64::from_bits(w),
                "Float32" => f32::from_bits(w as u32) as f64,
                "UInt8" | "UnsignedChar" | "UInt16" | "UnsignedShort" | "UInt32" | "UnsignedInt" | "UInt64"
                | "UnsignedLong" => w as f64,
                _ => signed(w),
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn le(layout: Layout, v: u64) -> Vec<u8> {
        if layout.header64 {
            v.to_le_bytes().to_vec()
        } else {
            (v as u32).to_le_bytes().to_vec()
        }
    }

    #[test]
    fn every_layout_gives_back_the_bytes() {
        let data: Vec<u8> = (0..1000u32).flat_map(|i| (i as f64 * 0.37).to_le_bytes()).collect();
        for header64 in [false, true] {
            for zlib in [false, true] {
                let layout = Layout { header64, big_endian: false, zlib };
                let (header, payload) = if zlib {
                    // Two blocks: 5000 bytes and the last 3000.
                    let blocks: Vec<Vec<u8>> = data
                        .chunks(5000)
                        .map(|c| {
                            let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
                            e.write_all(c).unwrap();
                            e.finish().unwrap()
                        })
                        .collect();
                    let mut h = [le(layout, 2), le(layout, 5000), le(layout, 3000)].concat();
                    blocks.iter().for_each(|b| h.extend(le(layout, b.len() as u64)));
                    (h, blocks.concat())
                } else {
                    (le(layout, data.len() as u64), data.clone())
                };
                let raw_bytes = [header.clone(), payload.clone(), b"trailing".to_vec()].concat();
                assert_eq!(raw(&raw_bytes, layout).unwrap(), data);
                let apart = format!("{}{}", STANDARD.encode(&header), STANDARD.encode(&payload));
                assert_eq!(base64(apart.as_bytes(), layout).unwrap(), data, "{layout:?} header encoded apart");
                let together = STANDARD.encode([header.clone(), payload.clone()].concat());
                assert_eq!(base64(together.as_bytes(), layout).unwrap(), data, "{layout:?} encoded together");
            }
        }
    }

    #[test]
    fn values_of_every_width_and_sign() {
        let l = Layout::default();
        assert_eq!(values(&[0xff, 0x01], "Int8", l).unwrap(), vec![-1.0, 1.0]);
        assert_eq!(values(&(-3i32).to_le_bytes(), "Int32", l).unwrap(), vec![-3.0]);
        assert_eq!(values(&u32::MAX.to_le_bytes(), "UInt32", l).unwrap(), vec![u32::MAX as f64]);
        let x = 0.1f64 + 0.2;
        assert_eq!(values(&x.to_le_bytes(), "Float64", l).unwrap()[0].to_bits(), x.to_bits());
        let be = Layout { big_endian: true, ..l };
        assert_eq!(values(&x.to_be_bytes(), "Float64", be).unwrap()[0].to_bits(), x.to_bits());
        assert!(values(&[0; 3], "Int16", l).is_err());
    }
}
