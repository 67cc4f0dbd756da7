//! What the OBJ and MTL loaders would drop without a word, said with file and line: tobj
//! skips a statement it does not know (a mistyped `ff 1 2 3`, a mangled `newmtl`) and a
//! `usemtl` of a material the library lacks, and the image is silently wrong. Statements of
//! the formats that wavepath does not render (points, lines, free-form geometry) are said
//! too, once each.

use std::path::Path;

/// OBJ statements tobj reads into the mesh.
const OBJ_READ: [&str; 11] = [
    "v", "vt", "vn", "f", "g", "o", "s", "mtllib", "usemtl", "vp", "#",
];

/// OBJ statements of the format that wavepath does not render.
const OBJ_NOT_RENDERED: [&str; 26] = [
    "p",
    "l",
    "cstype",
    "deg",
    "bmat",
    "step",
    "curv",
    "curv2",
    "surf",
    "parm",
    "trim",
    "hole",
    "scrv",
    "sp",
    "end",
    "con",
    "mg",
    "ctech",
    "stech",
    "bevel",
    "c_interp",
    "d_interp",
    "lod",
    "shadow_obj",
    "trace_obj",
    "maplib",
];

/// MTL statements of the format (tobj reads them; wavepath uses those docs/scene-format.md
/// lists).
const MTL_KNOWN: [&str; 34] = [
    "newmtl",
    "Ka",
    "Kd",
    "Ks",
    "Ke",
    "Kt",
    "Tf",
    "Ns",
    "Ni",
    "d",
    "Tr",
    "illum",
    "sharpness",
    "map_Ka",
    "map_Kd",
    "map_Ks",
    "map_Ke",
    "map_Ns",
    "map_d",
    "map_bump",
    "map_Bump",
    "bump",
    "disp",
    "decal",
    "refl",
    "norm",
    "Pr",
    "Pm",
    "Ps",
    "Pc",
    "Pcr",
    "aniso",
    "anisor",
    "map_Pr",
];

/// At most this many warnings per file, then a count of the rest.
const MOST_WARNINGS: usize = 10;

/// What a scan of an OBJ file found.
#[derive(Debug, Default)]
pub struct ObjStatements {
    /// Warnings, each naming the file and the line.
    pub warnings: Vec<String>,
    /// Every `usemtl`: its line and the material it names.
    pub usemtl: Vec<(usize, String)>,
}

/// Scans the OBJ `text` of `path` for statements tobj would skip and for its `usemtl`s.
pub fn scan_obj(path: &Path, text: &str) -> ObjStatements {
    let mut found = ObjStatements::default();
    let mut warnings = Warnings::new(path);
    let mut not_rendered: Vec<&str> = Vec::new();
    for (index, line) in text.lines().enumerate() {
        let line_no = index + 1;
        warnings.nul_byte(line_no, line);
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        if key.starts_with('#') {
            continue;
        }
        if key == "usemtl" {
            found
                .usemtl
                .push((line_no, words.collect::<Vec<_>>().join(" ")));
        } else if let Some(&kind) = OBJ_NOT_RENDERED.iter().find(|k| **k == key) {
            if !not_rendered.contains(&kind) {
                not_rendered.push(kind);
                warnings.push(
                    line_no,
                    format!(
                        "`{kind}` statements (points, lines or free-form geometry) are not rendered"
                    ),
                );
            }
        } else if !OBJ_READ.contains(&key) {
            warnings.push(line_no, format!("unknown statement `{key}` ignored"));
        }
    }
    found.warnings = warnings.finish();
    found
}

/// Warnings for the statements of the MTL `text` of `path` that no MTL reader knows.
pub fn scan_mtl(path: &Path, text: &str) -> Vec<String> {
    let mut warnings = Warnings::new(path);
    for (index, line) in text.lines().enumerate() {
        let line_no = index + 1;
        warnings.nul_byte(line_no, line);
        let Some(key) = line.split_whitespace().next() else {
            continue;
        };
        if !key.starts_with('#') && !MTL_KNOWN.contains(&key) {
            warnings.push(line_no, format!("unknown statement `{key}` ignored"));
        }
    }
    warnings.finish()
}

/// The line of the OBJ `text` that made tobj fail with `error`, found by tobj's own rules
/// for the statement kind the error is about (tobj says what failed, not where), or `None`
/// when no line breaks them.
pub fn obj_error_line(text: &str, error: &tobj::LoadError) -> Option<usize> {
    use tobj::LoadError::*;
    // Positions, texture coordinates and normals in the whole file, for indices.
    let totals = text.lines().fold([0usize; 3], |mut totals, line| {
        if let Some(slot) = attribute_slot(line.split_whitespace().next()) {
            totals[slot] += 1;
        }
        totals
    });
    let mut counts = [0usize; 3];
    for (index, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let key = words.next();
        let values: Vec<&str> = words.collect();
        let floats = |n: usize| {
            values
                .iter()
                .take(n)
                .filter(|w| w.parse::<f32>().is_ok())
                .count()
                == n
        };
        let broken = match (key, error) {
            (Some("v"), PositionParseError) => {
                !floats(3) || (values.len() == 4 && values[3].parse::<f32>().is_err())
            }
            (Some("v"), ScalingByZeroError) => {
                values.len() == 4 && values[3].parse::<f32>() == Ok(0.0)
            }
            (Some("v"), ColorParseError) => values.len() == 5 || values.len() > 6,
            (Some("vt"), TexcoordParseError) => !floats(2),
            (Some("vn"), NormalParseError) => !floats(3),
            (Some("f" | "l"), FaceParseError) => {
                values.iter().any(|v| face_vertex(v, counts).is_none())
            }
            (Some("f" | "l"), FaceVertexOutOfBounds) => out_of(&values, counts, totals, 0),
            (Some("f" | "l"), FaceTexCoordOutOfBounds) => out_of(&values, counts, totals, 1),
            (Some("f" | "l"), FaceNormalOutOfBounds) => out_of(&values, counts, totals, 2),
            _ => false,
        };
        if broken {
            return Some(index + 1);
        }
        if let Some(slot) = attribute_slot(key) {
            counts[slot] += 1;
        }
    }
    None
}

/// Which of a face vertex's indices a statement adds to: positions (`v`) 0, texture
/// coordinates (`vt`) 1, normals (`vn`) 2.
fn attribute_slot(key: Option<&str>) -> Option<usize> {
    match key {
        Some("v") => Some(0),
        Some("vt") => Some(1),
        Some("vn") => Some(2),
        _ => None,
    }
}

/// A face vertex `v`, `v/t`, `v//n` or `v/t/n` as tobj resolves it with `counts` of each
/// attribute read so far: each index from 0, or `None` for an absent one; `None` overall
/// where tobj refuses it.
fn face_vertex(word: &str, counts: [usize; 3]) -> Option<[Option<isize>; 3]> {
    let mut indices = [None; 3];
    for (slot, part) in word.split('/').enumerate() {
        if part.is_empty() {
            continue;
        }
        let x: isize = part.parse().ok()?;
        *indices.get_mut(slot)? = Some(if x < 0 {
            counts[slot] as isize + x
        } else {
            x - 1
        });
    }
    Some(indices)
}

/// Whether a face's `values` index attribute `slot` outside the file's `totals`.
fn out_of(values: &[&str], counts: [usize; 3], totals: [usize; 3], slot: usize) -> bool {
    values.iter().any(|word| {
        face_vertex(word, counts)
            .and_then(|indices| indices[slot])
            .is_some_and(|i| i < 0 || i as usize >= totals[slot])
    })
}

/// A file's warnings, capped at [`MOST_WARNINGS`] with a count of the rest.
struct Warnings<'a> {
    path: &'a Path,
    said: Vec<String>,
    more: usize,
}

impl<'a> Warnings<'a> {
    fn new(path: &'a Path) -> Self {
        Self {
            path,
            said: Vec::new(),
            more: 0,
        }
    }

    fn push(&mut self, line: usize, what: String) {
        if self.said.len() < MOST_WARNINGS {
            self.said
                .push(format!("{}:{line}: {what}", self.path.display()));
        } else {
            self.more += 1;
        }
    }

    /// Says that line `line` holds a NUL byte, if it does.
    fn nul_byte(&mut self, line: usize, text: &str) {
        if text.contains('\0') {
            self.push(line, "a NUL byte: the line is read without it".to_string());
        }
    }

    fn finish(mut self) -> Vec<String> {
        if self.more > 0 {
            self.said.push(format!(
                "{}: {} more such lines",
                self.path.display(),
                self.more
            ));
        }
        self.said
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_statements_nul_bytes_and_usemtl_are_found_with_their_lines() {
        let path = Path::new("m.obj");
        let text = "# c\nv 0 0 0\nff 1 2 3\nusemtl light\nl 1 2\nl 2 3\nf 1\0 2 3\n";
        let found = scan_obj(path, text);
        assert_eq!(found.usemtl, vec![(4, "light".to_string())]);
        assert_eq!(found.warnings.len(), 3, "{:?}", found.warnings);
        assert!(found.warnings[0].starts_with("m.obj:3: unknown statement `ff`"));
        assert!(found.warnings[1].starts_with("m.obj:5: `l`"), "said once");
        assert!(found.warnings[2].starts_with("m.obj:7: a NUL byte"));
        let mtl = scan_mtl(
            Path::new("m.mtl"),
            "newmtl a\nKd 1 1 1\nnewmt light\nKe 1 1 1\n",
        );
        assert_eq!(
            mtl,
            vec!["m.mtl:3: unknown statement `newmt` ignored".to_string()]
        );
        let many = "zz\n".repeat(25);
        let capped = scan_mtl(Path::new("x.mtl"), &many);
        assert_eq!(capped.len(), MOST_WARNINGS + 1);
        assert!(capped[MOST_WARNINGS].contains("15 more"), "{capped:?}");
    }

    #[test]
    fn the_line_tobj_failed_on_is_found() {
        use tobj::LoadError::*;
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1 2 3\nv 1 x 0\nvt 1\nf 1 2 q\nf 1 2 9\nf 1/5 2 3\nf -9 1 2\n";
        assert_eq!(obj_error_line(text, &PositionParseError), Some(6));
        assert_eq!(obj_error_line(text, &TexcoordParseError), Some(7));
        assert_eq!(obj_error_line(text, &FaceParseError), Some(8));
        assert_eq!(obj_error_line(text, &FaceVertexOutOfBounds), Some(9));
        assert_eq!(obj_error_line(text, &FaceTexCoordOutOfBounds), Some(10));
        assert_eq!(obj_error_line("v 0 0 0 0\n", &ScalingByZeroError), Some(1));
        assert_eq!(obj_error_line("v 0 0 0 1 1\n", &ColorParseError), Some(1));
        assert_eq!(
            obj_error_line("v 0 0 0\nf -2 1 1\n", &FaceVertexOutOfBounds),
            Some(2)
        );
        assert_eq!(obj_error_line(text, &NormalParseError), None);
    }
}
