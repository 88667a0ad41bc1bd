//! glTF 2.0 meshes (`.gltf` JSON with external or base64 buffers, `.glb` binary), read with
//! the `gltf` crate for parsing and validation.
//!
//! (glTF file, its buffer files) => (vertices in the file's frame × `scale`, triangles)
//!
//! Every primitive of mode `TRIANGLES` of every node of the default scene is read (the first
//! scene when `scene` is not set; every mesh, untransformed, when the file has no scene), its
//! vertices taken through the node's world transform (the product of the node transforms
//! from the scene root), then scaled per axis. Other primitive modes, normals, materials,
//! textures, skins and morph targets are ignored; axes and units are the file's (glTF says
//! metres and +Y up: the collision's pose rotates it as needed).
//!
//! Buffers are read here, not by the crate's `import` (which would bring an image decoder):
//! the GLB binary chunk, files relative to the `.gltf` file, and base64 `data:` URIs.
//! Accessors are read here too, every offset and index checked, so that no file, however
//! malformed, panics: each problem is a [`GeometryError::MalformedMesh`] naming the file.

use crate::contact::geometry::{GeometryError, MeshData};
use gltf::accessor::{DataType, Dimensions};
use gltf::json::mesh::Semantic as JsonSemantic;
use gltf::json::validation::Checked;
use gltf::mesh::Mode;
use gltf::scene::Transform;
use gltf::{Accessor, Document, Semantic};
use nalgebra::{Matrix4, Quaternion, Translation3, UnitQuaternion, Vector3, Vector4};
use std::path::{Path, PathBuf};

/// Most vertices, and most triangles, read from one glTF file (over all the instances of
/// its meshes): 2^24.
pub const MAX_VERTICES: usize = 1 << 24;

fn bad(file: &Path, reason: impl Into<String>) -> GeometryError {
    GeometryError::MalformedMesh {
        file: file.to_path_buf(),
        line: 0,
        reason: reason.into(),
    }
}

/// Reads a glTF 2.0 file (`.gltf` or `.glb`): the triangles of its default scene, scaled per
/// axis. External buffer files are relative to the folder of `file`.
pub fn load_gltf(file: &Path, scale: &Vector3<f64>) -> Result<MeshData, GeometryError> {
    let bytes = crate::load::file::read_bounded(file, crate::load::limits::MAX_MESH_BYTES, "file")
        .map_err(|e| bad(file, format!("cannot read the file: {}", e.reason)))?;
    parse_gltf(file, &bytes, scale)
}

/// [`load_gltf`] on bytes already read; `file` names it in errors and its folder is where
/// external buffer files are looked for.
pub fn parse_gltf(
    file: &Path,
    bytes: &[u8],
    scale: &Vector3<f64>,
) -> Result<MeshData, GeometryError> {
    let (doc, blob) = parse_document(file, bytes)?;
    let dir = file.parent().unwrap_or(Path::new(".")).to_path_buf();
    let mut buffers = Buffers {
        file,
        dir,
        blob,
        data: vec![None; doc.buffers().len()],
    };
    let instances = mesh_instances(file, &doc)?;
    let mut vertices: Vec<Vector3<f64>> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut read_primitives = 0usize;
    let mut other_modes = 0usize;
    for (mesh, world) in &instances {
        let flip = world.fixed_view::<3, 3>(0, 0).determinant() < 0.0;
        for p in mesh.primitives() {
            if p.mode() != Mode::Triangles {
                other_modes += 1;
                continue;
            }
            read_primitives += 1;
            let at = format!("meshes[{}].primitives[{}]", mesh.index(), p.index());
            let Some(pos) = p.get(&Semantic::Positions) else {
                return Err(bad(file, format!("{at} has no POSITION attribute")));
            };
            if pos.dimensions() != Dimensions::Vec3
                || pos.data_type() != DataType::F32
                || pos.normalized()
            {
                return Err(bad(
                    file,
                    format!(
                        "{at}: POSITION must be float VEC3, it is {:?} {:?}{}",
                        pos.data_type(),
                        pos.dimensions(),
                        if pos.normalized() { " normalized" } else { "" }
                    ),
                ));
            }
            let raw = read_accessor(file, &at, "POSITION", &pos, &mut buffers)?;
            let n = pos.count();
            let base = vertices.len();
            // Node instances repeat a mesh's vertices: the total is bounded, not the file.
            if base + n > MAX_VERTICES {
                return Err(bad(
                    file,
                    format!("more than {MAX_VERTICES} vertices over the scene's mesh instances"),
                ));
            }
            for k in 0..n {
                let c = |j: usize| {
                    let o = 12 * k + 4 * j;
                    f32::from_le_bytes([raw[o], raw[o + 1], raw[o + 2], raw[o + 3]]) as f64
                };
                let w = world * Vector4::new(c(0), c(1), c(2), 1.0);
                let v = Vector3::new(w.x * scale.x, w.y * scale.y, w.z * scale.z);
                if !v.iter().all(|x| x.is_finite()) {
                    return Err(bad(
                        file,
                        format!("{at}: vertex {k} is not finite ({}, {}, {})", v.x, v.y, v.z),
                    ));
                }
                vertices.push(v);
            }
            let indices: Vec<u32> = match p.indices() {
                Some(acc) => read_indices(file, &at, &acc, &mut buffers)?,
                None => (0..n as u32).collect(),
            };
            if !indices.len().is_multiple_of(3) {
                return Err(bad(
                    file,
                    format!(
                        "{at}: {} {} is not a multiple of 3",
                        indices.len(),
                        if p.indices().is_some() {
                            "indices"
                        } else {
                            "vertices (no indices)"
                        }
                    ),
                ));
            }
            if let Some((k, &i)) = indices.iter().enumerate().find(|(_, i)| **i as usize >= n) {
                return Err(bad(
                    file,
                    format!("{at}: index {k} is {i}, out of range for the {n} vertices"),
                ));
            }
            if triangles.len() + indices.len() / 3 > MAX_VERTICES {
                return Err(bad(
                    file,
                    format!("more than {MAX_VERTICES} triangles over the scene's mesh instances"),
                ));
            }
            let b = base as u32;
            for t in indices.chunks_exact(3) {
                // A mirroring transform turns the winding: keep faces outward.
                triangles.push(if flip {
                    [b + t[0], b + t[2], b + t[1]]
                } else {
                    [b + t[0], b + t[1], b + t[2]]
                });
            }
        }
    }
    if read_primitives == 0 {
        return Err(bad(
            file,
            format!(
                "no triangle primitives ({} meshes placed in the scene, {other_modes} primitives of other modes)",
                instances.len()
            ),
        ));
    }
    if triangles.is_empty() || vertices.is_empty() {
        return Err(GeometryError::EmptyMesh {
            file: file.to_path_buf(),
        });
    }
    Ok((vertices, triangles))
}

/// Parses and validates the document; returns it with the GLB binary chunk, if any.
fn parse_document(file: &Path, bytes: &[u8]) -> Result<(Document, Option<Vec<u8>>), GeometryError> {
    if bytes.starts_with(b"glTF") {
        // The crate subtracts the 12-byte header from the declared length unchecked.
        let declared = bytes
            .get(8..12)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        match declared {
            Some(l) if l >= 12 => {}
            Some(l) => {
                return Err(bad(
                    file,
                    format!("invalid GLB: declared length {l} is shorter than its 12-byte header"),
                ));
            }
            None => {
                return Err(bad(
                    file,
                    format!(
                        "invalid GLB: {} bytes, shorter than the 12-byte header",
                        bytes.len()
                    ),
                ));
            }
        }
    }
    let g = gltf::Gltf::from_slice_without_validation(bytes)
        .map_err(|e| bad(file, format!("invalid glTF: {e}")))?;
    // gltf-json 1.4 indexes the POSITION accessor in its validation without a bounds check:
    // check it first so that a bad index is an error, not a panic.
    {
        let json = g.document.as_json();
        for (mi, m) in json.meshes.iter().enumerate() {
            for (pi, p) in m.primitives.iter().enumerate() {
                if let Some(i) = p.attributes.get(&Checked::Valid(JsonSemantic::Positions))
                    && i.value() >= json.accessors.len()
                {
                    return Err(bad(
                        file,
                        format!(
                            "invalid glTF: meshes[{mi}].primitives[{pi}].attributes.POSITION: accessor {} does not exist ({} accessors)",
                            i.value(),
                            json.accessors.len()
                        ),
                    ));
                }
            }
        }
    }
    let gltf::Gltf { document, blob } = g;
    let doc = Document::from_json(document.into_json())
        .map_err(|e| bad(file, format!("invalid glTF: {e}")))?;
    Ok((doc, blob))
}

/// The meshes to read with their world transforms.
fn mesh_instances<'a>(
    file: &Path,
    doc: &'a Document,
) -> Result<Vec<(gltf::Mesh<'a>, Matrix4<f64>)>, GeometryError> {
    let Some(scene) = doc.default_scene().or_else(|| doc.scenes().next()) else {
        return Ok(doc.meshes().map(|m| (m, Matrix4::identity())).collect());
    };
    let mut seen = vec![false; doc.nodes().len()];
    let mut out = Vec::new();
    let mut stack: Vec<(gltf::Node<'a>, Matrix4<f64>)> =
        scene.nodes().map(|n| (n, Matrix4::identity())).collect();
    stack.reverse();
    while let Some((node, parent)) = stack.pop() {
        let i = node.index();
        if std::mem::replace(&mut seen[i], true) {
            return Err(bad(
                file,
                format!(
                    "invalid glTF: node {i} is reached twice from scene {} (the node hierarchy must be a tree)",
                    scene.index()
                ),
            ));
        }
        let world = parent * local_transform(file, &node)?;
        if let Some(m) = node.mesh() {
            out.push((m, world));
        }
        let children: Vec<_> = node.children().collect();
        stack.extend(children.into_iter().rev().map(|c| (c, world)));
    }
    Ok(out)
}

/// A node's transform in its parent's frame.
fn local_transform(file: &Path, node: &gltf::Node) -> Result<Matrix4<f64>, GeometryError> {
    match node.transform() {
        Transform::Matrix { matrix } => {
            let m = Matrix4::from_fn(|r, c| matrix[c][r] as f64);
            if m.fixed_view::<1, 4>(3, 0) != nalgebra::RowVector4::new(0.0, 0.0, 0.0, 1.0) {
                return Err(bad(
                    file,
                    format!(
                        "node {}: matrix is not affine (its last row is not 0 0 0 1)",
                        node.index()
                    ),
                ));
            }
            Ok(m)
        }
        Transform::Decomposed {
            translation: t,
            rotation: r,
            scale: s,
        } => {
            let q = Quaternion::new(r[3] as f64, r[0] as f64, r[1] as f64, r[2] as f64);
            let norm = q.norm();
            if !(norm.is_finite() && norm > 0.0) {
                return Err(bad(
                    file,
                    format!(
                        "node {}: rotation {r:?} is not a finite non-zero quaternion",
                        node.index()
                    ),
                ));
            }
            let rot = UnitQuaternion::from_quaternion(q).to_homogeneous();
            let tr = Translation3::new(t[0] as f64, t[1] as f64, t[2] as f64).to_homogeneous();
            let sc = Matrix4::new_nonuniform_scaling(&Vector3::new(
                s[0] as f64,
                s[1] as f64,
                s[2] as f64,
            ));
            Ok(tr * rot * sc)
        }
    }
}

/// The index list of a primitive, widened to u32.
fn read_indices(
    file: &Path,
    at: &str,
    acc: &Accessor,
    buffers: &mut Buffers,
) -> Result<Vec<u32>, GeometryError> {
    let size = match acc.data_type() {
        DataType::U8 => 1,
        DataType::U16 => 2,
        DataType::U32 => 4,
        other => {
            return Err(bad(
                file,
                format!("{at}: indices must be unsigned bytes, shorts or ints, they are {other:?}"),
            ));
        }
    };
    if acc.dimensions() != Dimensions::Scalar {
        return Err(bad(
            file,
            format!(
                "{at}: indices must be SCALAR, they are {:?}",
                acc.dimensions()
            ),
        ));
    }
    let raw = read_accessor(file, at, "indices", acc, buffers)?;
    Ok(raw
        .chunks_exact(size)
        .map(|b| match b {
            [x] => *x as u32,
            [x, y] => u16::from_le_bytes([*x, *y]) as u32,
            [x, y, z, w] => u32::from_le_bytes([*x, *y, *z, *w]),
            _ => 0, // chunks_exact(size) gives only these lengths
        })
        .collect())
}

/// The accessor's elements, tightly packed (stride removed), every range checked.
fn read_accessor(
    file: &Path,
    at: &str,
    what: &str,
    acc: &Accessor,
    buffers: &mut Buffers,
) -> Result<Vec<u8>, GeometryError> {
    let name = format!("{at}: {what} (accessor {})", acc.index());
    if acc.sparse().is_some() {
        return Err(bad(
            file,
            format!("{name}: sparse accessors are not supported"),
        ));
    }
    let Some(view) = acc.view() else {
        return Err(bad(file, format!("{name} has no bufferView")));
    };
    let elem = acc.size();
    let stride = view.stride().unwrap_or(elem);
    if stride < elem {
        return Err(bad(
            file,
            format!(
                "{name}: byteStride {stride} of bufferView {} is less than the element size {elem}",
                view.index()
            ),
        ));
    }
    let count = acc.count();
    let view_end = view.offset().checked_add(view.length());
    let needed = match count {
        0 => Some(0),
        n => (n - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(elem))
            .and_then(|x| x.checked_add(acc.offset())),
    };
    let (Some(view_end), Some(needed)) = (view_end, needed) else {
        return Err(bad(file, format!("{name}: offsets overflow")));
    };
    if needed > view.length() {
        return Err(bad(
            file,
            format!(
                "{name}: {count} elements at offset {} need {needed} bytes, bufferView {} has {}",
                acc.offset(),
                view.index(),
                view.length()
            ),
        ));
    }
    let buffer = view.buffer();
    let data = buffers.get(&buffer)?;
    if view_end > data.len() {
        return Err(bad(
            file,
            format!(
                "bufferView {} ends at byte {view_end}, past the {} bytes of buffer {}",
                view.index(),
                data.len(),
                buffer.index()
            ),
        ));
    }
    let bytes = &data[view.offset()..view_end];
    let mut out = Vec::with_capacity(count * elem);
    for k in 0..count {
        let start = acc.offset() + k * stride;
        out.extend_from_slice(&bytes[start..start + elem]);
    }
    Ok(out)
}

/// The buffers of a document, read when first needed.
struct Buffers<'f> {
    file: &'f Path,
    dir: PathBuf,
    blob: Option<Vec<u8>>,
    data: Vec<Option<Vec<u8>>>,
}

impl Buffers<'_> {
    fn get(&mut self, buffer: &gltf::Buffer) -> Result<&[u8], GeometryError> {
        let i = buffer.index();
        if self.data.get(i).is_some_and(|d| d.is_none()) {
            let bytes = self.read(buffer)?;
            if bytes.len() < buffer.length() {
                return Err(bad(
                    self.file,
                    format!(
                        "buffer {i} has {} bytes, byteLength says {}",
                        bytes.len(),
                        buffer.length()
                    ),
                ));
            }
            self.data[i] = Some(bytes);
        }
        match self.data.get(i) {
            Some(Some(d)) => Ok(d),
            _ => Err(bad(self.file, format!("buffer {i} does not exist"))),
        }
    }

    fn read(&self, buffer: &gltf::Buffer) -> Result<Vec<u8>, GeometryError> {
        let i = buffer.index();
        match buffer.source() {
            gltf::buffer::Source::Bin => self.blob.clone().ok_or_else(|| {
                bad(
                    self.file,
                    format!("buffer {i} is the GLB binary chunk, but the file has none"),
                )
            }),
            gltf::buffer::Source::Uri(uri) => {
                if let Some(data) = uri.strip_prefix("data:") {
                    let Some((head, payload)) = data.split_once(',') else {
                        return Err(bad(self.file, format!("buffer {i}: data URI without ','")));
                    };
                    if !head.ends_with(";base64") {
                        return Err(bad(
                            self.file,
                            format!("buffer {i}: data URI 'data:{head},…' is not base64"),
                        ));
                    }
                    return decode_base64(payload).map_err(|e| {
                        bad(self.file, format!("buffer {i}: bad base64 data URI: {e}"))
                    });
                }
                if has_scheme(uri) {
                    return Err(bad(
                        self.file,
                        format!(
                            "buffer {i}: URI '{uri}' is not supported (only files relative to the glTF file and base64 data URIs)"
                        ),
                    ));
                }
                let rel = percent_decode(uri).ok_or_else(|| {
                    bad(self.file, format!("buffer {i}: URI '{uri}' is not valid"))
                })?;
                let path = self.dir.join(rel);
                use crate::load::limits::MAX_MESH_BYTES;
                if buffer.length() as u64 > MAX_MESH_BYTES {
                    return Err(bad(
                        self.file,
                        format!(
                            "buffer {i}: byteLength {} is beyond the limit of {MAX_MESH_BYTES} bytes",
                            buffer.length()
                        ),
                    ));
                }
                // At most byteLength bytes of a regular file: the file may be larger.
                crate::load::file::read_prefix(&path, buffer.length() as u64, "buffer file")
                    .map_err(|e| {
                        bad(
                            self.file,
                            format!(
                                "buffer {i}: cannot read the buffer file '{}': {}",
                                path.display(),
                                e.reason
                            ),
                        )
                    })
            }
        }
    }
}

/// `scheme:` at the start of a URI (RFC 3986: a letter, then letters, digits, `+ - .`).
fn has_scheme(uri: &str) -> bool {
    match uri.split_once(':') {
        Some((s, _)) => {
            s.len() > 1
                && s.starts_with(|c: char| c.is_ascii_alphabetic())
                && s.chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'))
        }
        None => false,
    }
}

/// `%XX` escapes decoded; `None` on a bad escape or bytes that are not UTF-8.
fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut k = 0;
    while k < b.len() {
        if b[k] == b'%' {
            let hex = std::str::from_utf8(b.get(k + 1..k + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            k += 3;
        } else {
            out.push(b[k]);
            k += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Standard base64 (RFC 4648 alphabet, `=` padding optional).
fn decode_base64(s: &str) -> Result<Vec<u8>, String> {
    let s = s.trim_end_matches('=');
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let mut acc: u32 = 0;
    let mut bits = 0;
    for (k, c) in s.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return Err(format!("character {k} ({:?}) is not base64", c as char)),
        };
        acc = (acc << 6) | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    if bits >= 6 {
        return Err(format!(
            "{} characters is not a valid base64 length",
            s.len()
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_decodes_the_rfc_4648_vectors() {
        for (enc, dec) in [
            ("", ""),
            ("Zg==", "f"),
            ("Zm8=", "fo"),
            ("Zm9v", "foo"),
            ("Zm9vYg==", "foob"),
            ("Zm9vYmE=", "fooba"),
            ("Zm9vYmFy", "foobar"),
            ("Zm9vYmFy", "foobar"),
        ] {
            assert_eq!(decode_base64(enc).unwrap(), dec.as_bytes(), "{enc}");
        }
        assert_eq!(decode_base64("/+8A").unwrap(), [0xff, 0xef, 0x00]);
        assert!(decode_base64("Zm9v!").is_err());
        assert!(decode_base64("Z").is_err());
    }

    #[test]
    fn uris_decode_and_schemes_are_recognized() {
        assert_eq!(
            percent_decode("my%20cube.bin").as_deref(),
            Some("my cube.bin")
        );
        assert_eq!(percent_decode("a%2").as_deref(), None);
        assert_eq!(percent_decode("a%zz").as_deref(), None);
        assert!(has_scheme("http://example/x.bin"));
        assert!(has_scheme("file:///x.bin"));
        assert!(!has_scheme("sub/x.bin"));
        assert!(!has_scheme("x.bin"));
    }

    #[test]
    fn malformed_headers_are_errors_not_panics() {
        let f = Path::new("m.glb");
        let one = Vector3::new(1.0, 1.0, 1.0);
        let mut glb = b"glTF".to_vec();
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&4u32.to_le_bytes());
        let e = parse_gltf(f, &glb, &one).unwrap_err().to_string();
        assert!(
            e.contains("m.glb") && e.contains("declared length 4"),
            "{e}"
        );
        let e = parse_gltf(f, b"glTF\x02\0", &one).unwrap_err().to_string();
        assert!(e.contains("invalid GLB"), "{e}");
        let e = parse_gltf(f, b"", &one).unwrap_err().to_string();
        assert!(e.contains("invalid glTF"), "{e}");
    }
}
