//! A Mitsuba scene file as Mitsuba 3's parser reads it, before any plugin is interpreted:
//! the XML elements of the file and of every `<include>`d one, each with the file, line
//! and column it came from; `<default>` parameters and `$name` substituted in every
//! attribute (`\$` stays a dollar sign); and the property names of files older than
//! version 2.0 upgraded to their current names (camelCase to snake_case, `diffuse`'s
//! `diffuse_reflectance` to `reflectance`), as `src/core/parser.cpp` does per file.

use anyhow::{Context, Result, anyhow, bail};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Where an element is: its file, and its line and column there (from 1).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The file.
    pub file: Arc<PathBuf>,
    /// Line, from 1.
    pub line: u32,
    /// Column, from 1.
    pub column: u32,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file.display(), self.line, self.column)
    }
}

/// One XML element of the scene, with parameters substituted.
#[derive(Clone, Debug)]
pub struct Element {
    /// The tag (`shape`, `float`, `transform`, …).
    pub tag: String,
    /// The attributes in file order, `$name`s substituted.
    pub attributes: Vec<(String, String)>,
    /// The child elements (comments and text dropped).
    pub children: Vec<Element>,
    /// Where it is.
    pub at: Location,
}

impl Element {
    /// The value of attribute `name`, if present.
    pub fn attribute(&self, name: &str) -> Option<&str> {
        (self.attributes.iter())
            .find(|(key, _)| key == name)
            .map(|(_, value)| value.as_str())
    }

    /// The value of attribute `name`, or an error naming the element and where it is.
    pub fn required(&self, name: &str) -> Result<&str> {
        self.attribute(name)
            .ok_or_else(|| anyhow!("{}: <{}> needs a `{name}` attribute", self.at, self.tag))
    }
}

/// Parameters given on the command line (`--define NAME=VALUE`, Mitsuba's `-D`): they
/// win over the scene's `<default>`s.
pub type Defines = [(String, String)];

/// Reads the scene file at `path`: its root `<scene>` element, with every `<include>`
/// replaced by the included file's elements, every `<default>` consumed and every `$name`
/// substituted. Also returns every file read, in reading order (the scene's hash covers
/// them).
pub fn read(path: &Path, defines: &Defines) -> Result<(Element, Vec<PathBuf>)> {
    let mut reader = Reader {
        parameters: defines.to_vec(),
        including: Vec::new(),
        files: Vec::new(),
    };
    let root = reader.file(path, None)?;
    Ok((root, reader.files))
}

/// The state of one read: parameters, the chain of includes (to refuse a loop), the files.
struct Reader {
    /// (name, value): the command line's first, then the scene's `<default>`s.
    parameters: Vec<(String, String)>,
    /// The files being read, outermost first.
    including: Vec<PathBuf>,
    /// Every file read.
    files: Vec<PathBuf>,
}

impl Reader {
    /// The root `<scene>` of the file at `path` (included at `from`, if it is).
    fn file(&mut self, path: &Path, from: Option<&Location>) -> Result<Element> {
        let canonical = std::fs::canonicalize(path).with_context(|| match from {
            Some(at) => format!("{at}: cannot read included file {}", path.display()),
            None => format!("cannot read scene file {}", path.display()),
        })?;
        if self.including.contains(&canonical) {
            let at = from.map_or(String::new(), |at| format!("{at}: "));
            bail!(
                "{at}{} includes itself (through {})",
                path.display(),
                (self.including.iter())
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(" -> ")
            );
        }
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read scene file {}", path.display()))?;
        self.files.push(path.to_path_buf());
        let file = Arc::new(path.to_path_buf());
        let document = roxmltree::Document::parse(&text).map_err(|e| {
            let pos = e.pos();
            anyhow!(
                "{}:{}:{}: malformed XML: {e}",
                path.display(),
                pos.row,
                pos.col
            )
        })?;
        let root = document.root_element();
        let at = location(&document, &root, &file);
        if root.tag_name().name() != "scene" {
            bail!(
                "{at}: the root element is <{}>, not <scene>",
                root.tag_name().name()
            );
        }
        let version = match root.attribute("version") {
            Some(text) => parse_version(text).with_context(|| format!("{at}: version"))?,
            None => bail!("{at}: <scene> needs a `version` attribute"),
        };
        self.including.push(canonical);
        let children = self.children(&document, &root, &file, path, version >= (2, 0, 0));
        self.including.pop();
        Ok(Element {
            tag: "scene".to_string(),
            attributes: Vec::new(),
            children: children?,
            at,
        })
    }

    /// The child elements of `node` in `file` (at `path`), with `<default>`s consumed and
    /// `<include>`s expanded; property names upgraded unless `current`.
    fn children(
        &mut self,
        document: &roxmltree::Document<'_>,
        node: &roxmltree::Node<'_, '_>,
        file: &Arc<PathBuf>,
        path: &Path,
        current: bool,
    ) -> Result<Vec<Element>> {
        let mut out = Vec::new();
        for child in node.children().filter(|c| c.is_element()) {
            let at = location(document, &child, file);
            let tag = child.tag_name().name().to_string();
            let mut attributes = Vec::new();
            for attribute in child.attributes() {
                let value = self.substitute(attribute.value(), &at)?;
                attributes.push((attribute.name().to_string(), value));
            }
            let element = Element {
                tag,
                attributes,
                children: Vec::new(),
                at,
            };
            match element.tag.as_str() {
                "default" => {
                    let name = element.required("name")?.to_string();
                    let value = element.required("value")?.to_string();
                    // The command line's value wins; a repeated <default> keeps the first.
                    if !self.parameters.iter().any(|(known, _)| *known == name) {
                        self.parameters.push((name, value));
                    }
                }
                "include" => {
                    let included = path
                        .parent()
                        .unwrap_or(Path::new(""))
                        .join(element.required("filename")?);
                    let root = self.file(&included, Some(&element.at))?;
                    out.extend(root.children);
                }
                _ => {
                    let mut element = element;
                    element.children = self.children(document, &child, file, path, current)?;
                    if !current {
                        upgrade_from_version_1(&mut element);
                    }
                    out.push(element);
                }
            }
        }
        Ok(out)
    }

    /// `value` with every `$name` of a known parameter replaced (longest names first, as
    /// Mitsuba does), `\$` kept as `$`, and any other `$name` an error.
    fn substitute(&self, value: &str, at: &Location) -> Result<String> {
        if !value.contains('$') {
            return Ok(value.to_string());
        }
        let mut by_length: Vec<&(String, String)> = self.parameters.iter().collect();
        by_length.sort_by_key(|(name, _)| std::cmp::Reverse(name.len()));
        let mut out = String::new();
        let mut rest = value;
        while let Some(dollar) = rest.find('$') {
            let escaped = rest[..dollar].ends_with('\\');
            out.push_str(&rest[..dollar - usize::from(escaped)]);
            rest = &rest[dollar + 1..];
            if escaped {
                out.push('$');
                continue;
            }
            match by_length
                .iter()
                .find(|(name, _)| rest.starts_with(name.as_str()))
            {
                Some((name, replacement)) => {
                    out.push_str(replacement);
                    rest = &rest[name.len()..];
                }
                None => {
                    let name: String = rest
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    bail!(
                        "{at}: undefined parameter ${name} (define it with <default name=\"{name}\" \
                         value=\"…\"/> or --define {name}=VALUE)"
                    );
                }
            }
        }
        out.push_str(rest);
        Ok(out)
    }
}

/// The location of `node` in `document`, read from `file`.
fn location(
    document: &roxmltree::Document<'_>,
    node: &roxmltree::Node<'_, '_>,
    file: &Arc<PathBuf>,
) -> Location {
    let pos = document.text_pos_at(node.range().start);
    Location {
        file: Arc::clone(file),
        line: pos.row,
        column: pos.col,
    }
}

/// `major.minor.patch` (missing parts are 0).
fn parse_version(text: &str) -> Result<(u32, u32, u32)> {
    let mut parts = text.trim().split('.');
    let mut next = || -> Result<u32> {
        match parts.next() {
            None => Ok(0),
            Some(part) => part
                .parse()
                .map_err(|_| anyhow!("`{text}` is not a version number")),
        }
    };
    let version = (next()?, next()?, next()?);
    if parts.next().is_some() {
        bail!("`{text}` is not a version number");
    }
    Ok(version)
}

/// Mitsuba's upgrade of a property element (one with a `name`) from a file older than
/// version 2.0: its name from camelCase to snake_case; and `diffuse`'s
/// `diffuse_reflectance` is its `reflectance`.
fn upgrade_from_version_1(element: &mut Element) {
    let plugin = element.attribute("type").map(str::to_string);
    for child in &mut element.children {
        for (key, value) in &mut child.attributes {
            if key == "name" {
                *value = camel_to_snake(value);
                if plugin.as_deref() == Some("diffuse") && value == "diffuse_reflectance" {
                    *value = "reflectance".to_string();
                }
            }
        }
    }
}

/// Mitsuba's `camel_to_underscore_case`: an underscore before an upper-case letter that
/// follows a lower-case one, and that letter and the upper-case ones after it lowered
/// (`toWorld` → `to_world`, `intIOR` → `int_ior`, `sampleCount` → `sample_count`).
pub fn camel_to_snake(name: &str) -> String {
    let chars: Vec<char> = name.chars().collect();
    let mut out = String::with_capacity(name.len() + 4);
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if i > 0 && chars[i - 1].is_ascii_lowercase() && c.is_ascii_uppercase() {
            out.push('_');
            out.push(c.to_ascii_lowercase());
            while i + 1 < chars.len() && chars[i + 1].is_ascii_uppercase() {
                i += 1;
                out.push(chars[i].to_ascii_lowercase());
            }
        } else {
            out.push(c);
        }
        i += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let path = dir.join(name);
        std::fs::write(&path, text).expect("writes");
        path
    }

    #[test]
    fn camel_case_names_become_mitsuba_3_names() {
        for (old, new) in [
            ("toWorld", "to_world"),
            ("maxDepth", "max_depth"),
            ("intIOR", "int_ior"),
            ("sampleCount", "sample_count"),
            ("fovAxis", "fov_axis"),
            ("alpha", "alpha"),
            ("UV", "UV"),
        ] {
            assert_eq!(camel_to_snake(old), new);
        }
    }

    #[test]
    fn defaults_defines_includes_and_old_names_are_applied() {
        let dir = tempfile::tempdir().expect("tempdir");
        write(
            dir.path(),
            "part.xml",
            "<scene version=\"0.5.0\">\n  <bsdf type=\"diffuse\"><rgb name=\"diffuseReflectance\" value=\"$grey\"/></bsdf>\n</scene>\n",
        );
        let main = write(
            dir.path(),
            "scene.xml",
            "<scene version=\"3.0.0\">\n  <default name=\"spp\" value=\"64\"/>\n  <default name=\"grey\" value=\"0.5\"/>\n  <integer name=\"n\" value=\"$spp\"/>\n  <string name=\"s\" value=\"\\$spp\"/>\n  <include filename=\"part.xml\"/>\n</scene>\n",
        );
        let defines = [("spp".to_string(), "8".to_string())];
        let (root, files) = read(&main, &defines).expect("reads");
        assert_eq!(files.len(), 2);
        assert_eq!(root.children.len(), 3);
        assert_eq!(
            root.children[0].attribute("value"),
            Some("8"),
            "the define wins"
        );
        assert_eq!(root.children[1].attribute("value"), Some("$spp"), "escaped");
        let bsdf = &root.children[2];
        assert_eq!(bsdf.children[0].attribute("name"), Some("reflectance"));
        assert_eq!(bsdf.children[0].attribute("value"), Some("0.5"));
        assert_eq!(bsdf.at.line, 2);
        assert!(bsdf.at.file.ends_with("part.xml"));
    }

    #[test]
    fn bad_files_are_refused_with_their_file_line_and_column() {
        let dir = tempfile::tempdir().expect("tempdir");
        let cases = [
            (
                "<scene version=\"2.0.0\">\n  <shape type=\"obj\">\n</scene>\n",
                "bad.xml:3:",
            ),
            ("<scene>\n</scene>\n", "needs a `version`"),
            ("<scene version=\"2.x\"/>", "not a version number"),
            (
                "<scene version=\"2.0.0\">\n <float name=\"a\" value=\"$nope\"/>\n</scene>",
                "bad.xml:2:2: undefined parameter $nope",
            ),
            (
                "<scene version=\"2.0.0\">\n <include filename=\"bad.xml\"/>\n</scene>",
                "includes itself",
            ),
            (
                "<scene version=\"2.0.0\">\n <include filename=\"none.xml\"/>\n</scene>",
                "bad.xml:2:2: cannot read included file",
            ),
        ];
        for (text, expected) in cases {
            let path = write(dir.path(), "bad.xml", text);
            let error = format!("{:#}", read(&path, &[]).expect_err(text));
            assert!(error.contains(expected), "{text}: {error}");
        }
    }
}
