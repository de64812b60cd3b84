//! C3D files (the biomechanics binary format): 3-D point data with the parameter section.
//!
//! Read: the 512-byte header (parameter block, point count, analog words per frame, first and
//! last frame, scale, data start block, frame rate), the parameter section (groups and
//! parameters; `POINT:LABELS`, `LABELS2`, `USED`, `SCALE`, `RATE`, `DATA_START`, `UNITS`,
//! `FRAMES`), then the frames. Integer (scale > 0) and float (scale < 0) storage; processor
//! types Intel (84), DEC (85, VAX/PDP-11 floats) and MIPS/SGI (86, big-endian). A point whose
//! residual word is negative is missing (`NaN`). Analog samples are skipped.
//!
//! Write ([`write_c3d`]): a minimal file (header, a POINT group, the frames) in any of the
//! three processor types and both storages, used by the tests and by `nmsim trunk synth`.

use super::{unit_scale, MarkerData, MarkerError};
use nalgebra::Vector3;
use std::collections::HashMap;
use std::path::Path;

/// Processor type of a C3D file: byte order and float format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Processor {
    /// Little-endian, IEEE floats (84).
    Intel,
    /// Little-endian integers, DEC (VAX F) floats (85).
    Dec,
    /// Big-endian, IEEE floats (86).
    Mips,
}

impl Processor {
    fn code(self) -> u8 {
        match self {
            Processor::Intel => 84,
            Processor::Dec => 85,
            Processor::Mips => 86,
        }
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    processor: Processor,
    source: &'a str,
}

impl Reader<'_> {
    fn bad(&self, offset: usize, message: impl Into<String>) -> MarkerError {
        MarkerError::Malformed {
            path: self.source.to_string(),
            place: format!("byte {offset}"),
            message: message.into(),
        }
    }

    fn slice(&self, offset: usize, len: usize, what: &str) -> Result<&[u8], MarkerError> {
        self.bytes.get(offset..offset + len).ok_or_else(|| {
            self.bad(
                offset,
                format!(
                    "the file ends ({} bytes) before the {what} ({len} bytes at byte {offset})",
                    self.bytes.len()
                ),
            )
        })
    }

    fn u8(&self, offset: usize, what: &str) -> Result<u8, MarkerError> {
        Ok(self.slice(offset, 1, what)?[0])
    }

    fn i8(&self, offset: usize, what: &str) -> Result<i8, MarkerError> {
        Ok(self.u8(offset, what)? as i8)
    }

    fn u16(&self, offset: usize, what: &str) -> Result<u16, MarkerError> {
        let b = self.slice(offset, 2, what)?;
        Ok(match self.processor {
            Processor::Mips => u16::from_be_bytes([b[0], b[1]]),
            _ => u16::from_le_bytes([b[0], b[1]]),
        })
    }

    fn i16(&self, offset: usize, what: &str) -> Result<i16, MarkerError> {
        Ok(self.u16(offset, what)? as i16)
    }

    fn f32(&self, offset: usize, what: &str) -> Result<f32, MarkerError> {
        let b = self.slice(offset, 4, what)?;
        Ok(match self.processor {
            Processor::Intel => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            Processor::Mips => f32::from_be_bytes([b[0], b[1], b[2], b[3]]),
            Processor::Dec => dec_to_ieee([b[0], b[1], b[2], b[3]]),
        })
    }
}

/// Converts a DEC (VAX F) float, as stored (two little-endian 16-bit words, the most
/// significant first), to IEEE. The exponent bias differs by 2, hence the division by 4.
fn dec_to_ieee(b: [u8; 4]) -> f32 {
    if b == [0; 4] {
        return 0.0;
    }
    f32::from_le_bytes([b[2], b[3], b[0], b[1]]) / 4.0
}

/// Inverse of [`dec_to_ieee`].
fn ieee_to_dec(v: f32) -> [u8; 4] {
    if v == 0.0 {
        return [0; 4];
    }
    let b = (v * 4.0).to_le_bytes();
    [b[2], b[3], b[0], b[1]]
}

/// A parameter's raw value.
#[derive(Debug, Clone)]
enum Value {
    Chars { dims: Vec<usize>, bytes: Vec<u8> },
    Ints(Vec<i32>),
    Floats(Vec<f32>),
}

impl Value {
    fn first_number(&self) -> Option<f64> {
        match self {
            Value::Ints(v) => v.first().map(|x| *x as f64),
            Value::Floats(v) => v.first().map(|x| *x as f64),
            Value::Chars { .. } => None,
        }
    }

    /// A character array as strings: the first dimension is the string length.
    fn strings(&self) -> Option<Vec<String>> {
        match self {
            Value::Chars { dims, bytes } => {
                if dims.is_empty() {
                    return Some(vec![String::from_utf8_lossy(bytes).trim().to_string()]);
                }
                let len = dims[0].max(1);
                Some(
                    bytes
                        .chunks(len)
                        .map(|c| {
                            String::from_utf8_lossy(c)
                                .trim_matches(|ch: char| ch == '\0' || ch.is_whitespace())
                                .to_string()
                        })
                        .collect(),
                )
            }
            _ => None,
        }
    }
}

/// Reads a C3D file from disk.
pub fn read_c3d(path: &Path) -> Result<MarkerData, MarkerError> {
    let bytes = std::fs::read(path).map_err(|source| MarkerError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_c3d(&bytes, &path.display().to_string())
}

/// Parses the bytes of a C3D file; `source` names it in error messages.
pub fn parse_c3d(bytes: &[u8], source: &str) -> Result<MarkerData, MarkerError> {
    let mut reader = Reader {
        bytes,
        processor: Processor::Intel,
        source,
    };
    if bytes.len() < 512 {
        return Err(reader.bad(
            0,
            format!(
                "a C3D file needs a 512-byte header, the file has {} bytes",
                bytes.len()
            ),
        ));
    }
    if bytes[1] != 0x50 {
        return Err(reader.bad(
            1,
            format!(
                "expected the C3D key byte 0x50 at byte 1, found {:#04x}: not a C3D file",
                bytes[1]
            ),
        ));
    }
    let parameter_block = bytes[0] as usize;
    if parameter_block == 0 {
        return Err(reader.bad(0, "the parameter section block number is 0"));
    }
    let parameter_start = (parameter_block - 1) * 512;
    let processor_code = reader.u8(parameter_start + 3, "parameter section header")?;
    reader.processor = match processor_code {
        84 => Processor::Intel,
        85 => Processor::Dec,
        86 => Processor::Mips,
        other => {
            return Err(reader.bad(
                parameter_start + 3,
                format!("unknown processor type {other} (expected 84 Intel, 85 DEC or 86 MIPS)"),
            ))
        }
    };
    let r = &reader;
    let header_points = r.u16(2, "header point count")? as usize;
    let header_analog = r.u16(4, "header analog count")? as usize;
    let first_frame = r.u16(6, "header first frame")? as usize;
    let last_frame = r.u16(8, "header last frame")? as usize;
    let header_scale = r.f32(12, "header scale")? as f64;
    let header_data_start = r.u16(16, "header data start")? as usize;
    let header_rate = r.f32(20, "header frame rate")? as f64;

    let parameters = parse_parameters(r, parameter_start)?;
    let get = |name: &str| parameters.get(&format!("POINT:{name}"));
    let n_point = get("USED")
        .and_then(|v| v.first_number())
        .map(|v| v as u16 as usize)
        .unwrap_or(header_points);
    let scale = get("SCALE")
        .and_then(|v| v.first_number())
        .unwrap_or(header_scale);
    let rate = get("RATE")
        .and_then(|v| v.first_number())
        .unwrap_or(header_rate);
    let data_start = get("DATA_START")
        .and_then(|v| v.first_number())
        .map(|v| v as u16 as usize)
        .unwrap_or(header_data_start);
    if !(rate.is_finite() && rate > 0.0) {
        return Err(r.bad(20, format!("the frame rate must be positive, found {rate}")));
    }
    if last_frame < first_frame {
        return Err(r.bad(
            8,
            format!("the last frame ({last_frame}) comes before the first ({first_frame})"),
        ));
    }
    let mut n_frame = last_frame - first_frame + 1;
    // Files with more than 65535 frames keep the count in POINT:FRAMES (as a float or an
    // unsigned word).
    if let Some(frames) = get("FRAMES").and_then(|v| v.first_number()) {
        let frames = if frames < 0.0 {
            frames + 65536.0
        } else {
            frames
        } as usize;
        if frames > n_frame {
            n_frame = frames;
        }
    }
    let mut labels: Vec<String> = get("LABELS").and_then(|v| v.strings()).unwrap_or_default();
    for extra in ["LABELS2", "LABELS3", "LABELS4"] {
        if let Some(more) = get(extra).and_then(|v| v.strings()) {
            labels.extend(more);
        }
    }
    if labels.len() < n_point {
        if labels.is_empty() && n_point > 0 {
            return Err(MarkerError::Malformed {
                path: source.to_string(),
                place: "parameter POINT:LABELS".into(),
                message: format!("the file has {n_point} points but no POINT:LABELS parameter"),
            });
        }
        return Err(MarkerError::Malformed {
            path: source.to_string(),
            place: "parameter POINT:LABELS".into(),
            message: format!(
                "POINT:USED is {n_point} but only {} labels are given",
                labels.len()
            ),
        });
    }
    labels.truncate(n_point);
    for (i, l) in labels.iter_mut().enumerate() {
        if l.is_empty() {
            *l = format!("Point{}", i + 1);
        }
    }
    let units = get("UNITS")
        .and_then(|v| v.strings())
        .and_then(|v| v.into_iter().next())
        .unwrap_or_else(|| "mm".to_string());
    let to_metres = unit_scale(&units).ok_or_else(|| MarkerError::Malformed {
        path: source.to_string(),
        place: "parameter POINT:UNITS".into(),
        message: format!("unknown units {units:?} (expected mm, cm or m)"),
    })?;
    if data_start == 0 {
        return Err(r.bad(16, "the data start block is 0"));
    }
    let float = scale < 0.0;
    let word = if float { 4 } else { 2 };
    let frame_bytes = n_point * 4 * word + header_analog * word;
    let data_offset = (data_start - 1) * 512;
    let needed = data_offset + n_frame * frame_bytes;
    if bytes.len() < needed {
        return Err(r.bad(
            bytes.len(),
            format!(
                "the file ends at byte {} but {n_frame} frames of {n_point} points ({} storage) need {needed} bytes from block {data_start}",
                bytes.len(),
                if float { "float" } else { "integer" }
            ),
        ));
    }
    let mut positions = Vec::with_capacity(n_frame * n_point);
    for f in 0..n_frame {
        let frame_offset = data_offset + f * frame_bytes;
        for p in 0..n_point {
            let at = frame_offset + p * 4 * word;
            let (xyz, residual) = if float {
                (
                    [
                        r.f32(at, "point data")? as f64,
                        r.f32(at + 4, "point data")? as f64,
                        r.f32(at + 8, "point data")? as f64,
                    ],
                    r.f32(at + 12, "point data")? as f64,
                )
            } else {
                let s = scale.abs();
                (
                    [
                        r.i16(at, "point data")? as f64 * s,
                        r.i16(at + 2, "point data")? as f64 * s,
                        r.i16(at + 4, "point data")? as f64 * s,
                    ],
                    r.i16(at + 6, "point data")? as f64,
                )
            };
            if residual < 0.0 || xyz.iter().any(|v| !v.is_finite()) {
                positions.push(Vector3::repeat(f64::NAN));
            } else {
                positions.push(Vector3::new(xyz[0], xyz[1], xyz[2]) * to_metres);
            }
        }
    }
    let times = (0..n_frame)
        .map(|f| (first_frame - 1 + f) as f64 / rate)
        .collect();
    Ok(MarkerData {
        names: labels,
        rate,
        times,
        positions,
        source: source.to_string(),
    })
}

/// Parses the parameter section into `GROUP:PARAMETER` → value (names upper-cased).
fn parse_parameters(r: &Reader, start: usize) -> Result<HashMap<String, Value>, MarkerError> {
    let mut groups: HashMap<i8, String> = HashMap::new();
    let mut raw: Vec<(i8, String, Value)> = Vec::new();
    let mut pos = start + 4;
    let end_limit = r.bytes.len();
    loop {
        if pos + 2 > end_limit {
            break;
        }
        let n_chars = r.i8(pos, "parameter name length")?;
        let id = r.i8(pos + 1, "parameter group id")?;
        if n_chars == 0 || id == 0 {
            break;
        }
        let len = n_chars.unsigned_abs() as usize;
        let name = String::from_utf8_lossy(r.slice(pos + 2, len, "parameter name")?)
            .trim()
            .to_ascii_uppercase();
        let offset_pos = pos + 2 + len;
        let next = r.i16(offset_pos, "parameter offset")?;
        if id < 0 {
            groups.insert(-id, name);
        } else {
            let kind = r.i8(offset_pos + 2, "parameter type")?;
            let n_dims = r.u8(offset_pos + 3, "parameter dimension count")? as usize;
            let dims: Vec<usize> = r
                .slice(offset_pos + 4, n_dims, "parameter dimensions")?
                .iter()
                .map(|&d| d as usize)
                .collect();
            let count: usize = dims
                .iter()
                .product::<usize>()
                .max(if n_dims == 0 { 1 } else { 0 });
            let data_at = offset_pos + 4 + n_dims;
            let value = match kind {
                -1 => Value::Chars {
                    dims: dims.clone(),
                    bytes: r.slice(data_at, count, "parameter characters")?.to_vec(),
                },
                1 => Value::Ints(
                    r.slice(data_at, count, "parameter bytes")?
                        .iter()
                        .map(|&b| b as i32)
                        .collect(),
                ),
                2 => Value::Ints(
                    (0..count)
                        .map(|i| {
                            r.i16(data_at + 2 * i, "parameter integers")
                                .map(|v| v as i32)
                        })
                        .collect::<Result<_, _>>()?,
                ),
                4 => Value::Floats(
                    (0..count)
                        .map(|i| r.f32(data_at + 4 * i, "parameter floats"))
                        .collect::<Result<_, _>>()?,
                ),
                other => {
                    return Err(r.bad(
                        offset_pos + 2,
                        format!(
                            "parameter {name}: unknown data type {other} (expected -1, 1, 2 or 4)"
                        ),
                    ))
                }
            };
            raw.push((id, name, value));
        }
        if next == 0 {
            break;
        }
        let next_pos = offset_pos as i64 + next as i64;
        if next_pos <= pos as i64 {
            return Err(r.bad(
                offset_pos,
                format!("parameter offset {next} points backwards"),
            ));
        }
        pos = next_pos as usize;
    }
    let mut out = HashMap::new();
    for (id, name, value) in raw {
        let group = groups
            .get(&id)
            .cloned()
            .unwrap_or_else(|| format!("GROUP{id}"));
        out.insert(format!("{group}:{name}"), value);
    }
    Ok(out)
}

/// Encodes marker data as a minimal C3D file (units mm, at most 255 markers, at most 65535
/// frames). With `float_storage` false the coordinates are 16-bit integers with a scale
/// chosen from the data's range.
pub fn format_c3d(data: &MarkerData, processor: Processor, float_storage: bool) -> Vec<u8> {
    let n_point = data.n_marker();
    let n_frame = data.n_frame();
    let max_abs = data
        .positions
        .iter()
        .flat_map(|p| p.iter().cloned())
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, v| m.max(v.abs() * 1e3));
    let scale: f32 = if float_storage {
        -0.1
    } else {
        ((max_abs / 32000.0).max(1e-3)) as f32
    };
    let put_u16 = |out: &mut Vec<u8>, v: u16| match processor {
        Processor::Mips => out.extend_from_slice(&v.to_be_bytes()),
        _ => out.extend_from_slice(&v.to_le_bytes()),
    };
    let put_f32 = |out: &mut Vec<u8>, v: f32| match processor {
        Processor::Intel => out.extend_from_slice(&v.to_le_bytes()),
        Processor::Mips => out.extend_from_slice(&v.to_be_bytes()),
        Processor::Dec => out.extend_from_slice(&ieee_to_dec(v)),
    };
    // Parameter section: built once to learn its size, then with the real data start block.
    let label_len = data
        .names
        .iter()
        .map(|n| n.len())
        .max()
        .unwrap_or(1)
        .clamp(1, 255);
    let build = |data_start: usize| -> Vec<u8> {
        let mut items: Vec<Vec<u8>> = Vec::new();
        {
            // The POINT group.
            let mut g = vec![5u8, (-1i8) as u8];
            g.extend_from_slice(b"POINT");
            put_u16(&mut g, 3);
            g.push(0);
            items.push(g);
        }
        let mut param = |name: &str, kind: i8, dims: &[u8], payload: Vec<u8>| {
            let mut p = vec![name.len() as u8, 1u8];
            p.extend_from_slice(name.as_bytes());
            let body_len = 2 + 1 + 1 + dims.len() + payload.len() + 1;
            put_u16(&mut p, body_len as u16);
            p.push(kind as u8);
            p.push(dims.len() as u8);
            p.extend_from_slice(dims);
            p.extend_from_slice(&payload);
            p.push(0);
            items.push(p);
        };
        let mut word = Vec::new();
        put_u16(&mut word, n_point as u16);
        param("USED", 2, &[], word);
        let mut f = Vec::new();
        put_f32(&mut f, scale);
        param("SCALE", 4, &[], f);
        let mut f = Vec::new();
        put_f32(&mut f, data.rate as f32);
        param("RATE", 4, &[], f);
        let mut word = Vec::new();
        put_u16(&mut word, data_start as u16);
        param("DATA_START", 2, &[], word);
        let mut labels = Vec::new();
        for name in &data.names {
            let mut b = name.as_bytes().to_vec();
            b.truncate(label_len);
            b.resize(label_len, b' ');
            labels.extend_from_slice(&b);
        }
        param("LABELS", -1, &[label_len as u8, n_point as u8], labels);
        param("UNITS", -1, &[2], b"mm".to_vec());
        // The last item's offset is 0.
        if let Some(last) = items.last_mut() {
            let at = 2 + last[0] as usize;
            last[at] = 0;
            last[at + 1] = 0;
        }
        let mut params = vec![1, 80, 0, processor.code()];
        for item in items {
            params.extend_from_slice(&item);
        }
        params
    };
    let param_blocks = build(0).len().div_ceil(512);
    let data_start = 2 + param_blocks;
    let mut params = build(data_start);
    params[2] = param_blocks as u8;
    params.resize(param_blocks * 512, 0);
    // Header.
    let mut header = vec![2u8, 0x50];
    put_u16(&mut header, n_point as u16);
    put_u16(&mut header, 0);
    put_u16(&mut header, 1);
    put_u16(&mut header, n_frame as u16);
    put_u16(&mut header, 0);
    put_f32(&mut header, scale);
    put_u16(&mut header, data_start as u16);
    put_u16(&mut header, 1);
    put_f32(&mut header, data.rate as f32);
    header.resize(512, 0);
    let mut out = header;
    out.extend_from_slice(&params);
    for frame in 0..n_frame {
        for p in data.frame(frame) {
            let missing = p.iter().any(|v| !v.is_finite());
            if float_storage {
                for d in 0..3 {
                    put_f32(&mut out, if missing { 0.0 } else { (p[d] * 1e3) as f32 });
                }
                put_f32(&mut out, if missing { -1.0 } else { 0.0 });
            } else {
                for d in 0..3 {
                    let v = if missing {
                        0
                    } else {
                        (p[d] * 1e3 / scale as f64).round() as i16
                    };
                    put_u16(&mut out, v as u16);
                }
                put_u16(&mut out, if missing { (-1i16) as u16 } else { 0 });
            }
        }
    }
    let padded = out.len().div_ceil(512) * 512;
    out.resize(padded, 0);
    out
}

/// Writes marker data as a C3D file (Intel, float storage, mm).
pub fn write_c3d(path: &Path, data: &MarkerData) -> Result<(), MarkerError> {
    std::fs::write(path, format_c3d(data, Processor::Intel, true)).map_err(|source| {
        MarkerError::Io {
            path: path.display().to_string(),
            source,
        }
    })
}
