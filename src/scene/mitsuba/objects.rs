//! A Mitsuba document's plugins as objects: each `<shape>`, `<bsdf>`, `<emitter>`, … with
//! its plugin name, its typed properties, the objects nested in it, and where each came
//! from. `<ref id>` becomes the object it names, wherever in the scene that is defined; a
//! reference to nothing, or a loop of references, is an error at the reference.
//!
//! Every property read is marked, so that once a scene is converted the properties no
//! reader asked for can be named ([`Object::unread`]): wavepath refuses those that would
//! change the image rather than skip them.

use super::document::{Element, Location};
use super::spectrum::Spectrum;
use super::transform::{number, numbers, parse_transform, vector};
use anyhow::{Result, anyhow, bail};
use glam::{DMat4, DVec3};
use std::cell::Cell;
use std::collections::HashMap;
use std::rc::Rc;

/// The tags that make objects.
const OBJECT_TAGS: [&str; 12] = [
    "shape",
    "bsdf",
    "emitter",
    "sensor",
    "film",
    "sampler",
    "rfilter",
    "integrator",
    "texture",
    "medium",
    "phase",
    "volume",
];

/// A property's value.
#[derive(Clone, Debug)]
pub enum Value {
    /// `<integer>`.
    Integer(i64),
    /// `<float>`.
    Float(f64),
    /// `<boolean>`.
    Boolean(bool),
    /// `<string>`.
    String(String),
    /// `<rgb>` (linear), or `<srgb>` decoded to linear.
    Rgb([f64; 3]),
    /// `<spectrum>` without a plugin type.
    Spectrum(Spectrum),
    /// `<vector>` or `<point>`.
    Vector(DVec3),
    /// `<transform>`.
    Transform(DMat4),
    /// A named nested object or reference (a texture as a BSDF's reflectance, say).
    Object(Rc<Object>),
}

/// One named property.
#[derive(Debug)]
pub struct Property {
    /// Its name (current, snake_case).
    pub name: String,
    /// Its value.
    pub value: Value,
    /// Where it is.
    pub at: Location,
    read: Cell<bool>,
}

/// One plugin instance.
#[derive(Debug)]
pub struct Object {
    /// The tag: `shape`, `bsdf`, … (`scene` for the root).
    pub class: String,
    /// The plugin (`type` attribute): `obj`, `diffuse`, …
    pub plugin: String,
    /// Its `id`, if it has one.
    pub id: Option<String>,
    /// Where it is.
    pub at: Location,
    /// Its properties, named objects included.
    pub properties: Vec<Property>,
    /// The objects nested in it without a name (a shape's BSDF and emitter, the scene's
    /// shapes), each marked when a reader takes it.
    pub children: Vec<(Rc<Object>, Cell<bool>)>,
}

impl Object {
    /// The property `name`, marked as read.
    pub fn property(&self, name: &str) -> Option<&Property> {
        let found = self.properties.iter().find(|p| p.name == name)?;
        found.read.set(true);
        Some(found)
    }

    /// The float property `name` (an integer too), or `default`.
    pub fn float(&self, name: &str, default: f64) -> Result<f64> {
        match self.property(name) {
            None => Ok(default),
            Some(p) => match &p.value {
                Value::Float(v) => Ok(*v),
                Value::Integer(v) => Ok(*v as f64),
                _ => bail!("{}: `{name}` of {} is not a number", p.at, self.describe()),
            },
        }
    }

    /// The integer property `name`, or `default`.
    pub fn integer(&self, name: &str, default: i64) -> Result<i64> {
        match self.property(name) {
            None => Ok(default),
            Some(p) => match &p.value {
                Value::Integer(v) => Ok(*v),
                _ => bail!(
                    "{}: `{name}` of {} is not an integer",
                    p.at,
                    self.describe()
                ),
            },
        }
    }

    /// The boolean property `name`, or `default`.
    pub fn boolean(&self, name: &str, default: bool) -> Result<bool> {
        match self.property(name) {
            None => Ok(default),
            Some(p) => match &p.value {
                Value::Boolean(v) => Ok(*v),
                _ => bail!("{}: `{name}` of {} is not a boolean", p.at, self.describe()),
            },
        }
    }

    /// The string property `name`, if present.
    pub fn string(&self, name: &str) -> Result<Option<&str>> {
        match self.property(name) {
            None => Ok(None),
            Some(p) => match &p.value {
                Value::String(v) => Ok(Some(v)),
                _ => bail!("{}: `{name}` of {} is not a string", p.at, self.describe()),
            },
        }
    }

    /// The transform property `name`, or the identity.
    pub fn transform(&self, name: &str) -> Result<DMat4> {
        match self.property(name) {
            None => Ok(DMat4::IDENTITY),
            Some(p) => match &p.value {
                Value::Transform(m) => Ok(*m),
                _ => bail!(
                    "{}: `{name}` of {} is not a transform",
                    p.at,
                    self.describe()
                ),
            },
        }
    }

    /// The unnamed nested objects of tag `class`, marked as taken.
    pub fn children_of(&self, class: &str) -> Vec<Rc<Object>> {
        (self.children.iter())
            .filter(|(child, _)| child.class == class)
            .map(|(child, taken)| {
                taken.set(true);
                Rc::clone(child)
            })
            .collect()
    }

    /// The nested objects of tag `class`, unnamed or named (a film's `rfilter`), marked
    /// as taken.
    pub fn nested(&self, class: &str) -> Vec<Rc<Object>> {
        let mut found = self.children_of(class);
        for property in &self.properties {
            if let Value::Object(object) = &property.value
                && object.class == class
            {
                property.read.set(true);
                found.push(Rc::clone(object));
            }
        }
        found
    }

    /// The properties and nested objects no reader asked for.
    pub fn unread(&self) -> Vec<String> {
        let properties = (self.properties.iter())
            .filter(|p| !p.read.get())
            .map(|p| format!("{}: `{}`", p.at, p.name));
        let children = (self.children.iter())
            .filter(|(_, taken)| !taken.get())
            .map(|(child, _)| format!("{}: a <{}>", child.at, child.class));
        properties.chain(children).collect()
    }

    /// `<shape type="obj">`, for messages.
    pub fn describe(&self) -> String {
        format!("<{} type=\"{}\">", self.class, self.plugin)
    }
}

/// The objects of the document whose root is `scene` (a `<scene>`).
pub fn objects(scene: &Element) -> Result<Object> {
    let mut by_id = HashMap::new();
    collect_ids(scene, &mut by_id)?;
    let mut builder = Builder {
        by_id,
        built: HashMap::new(),
        building: Vec::new(),
    };
    builder.object(scene, "scene")
}

/// Every element with an `id`, by id; two with one id are an error.
fn collect_ids<'a>(element: &'a Element, by_id: &mut HashMap<String, &'a Element>) -> Result<()> {
    for child in &element.children {
        if let Some(id) = child.attribute("id")
            && OBJECT_TAGS.contains(&child.tag.as_str())
            && let Some(first) = by_id.insert(id.to_string(), child)
        {
            bail!(
                "{}: a second object with id `{id}` (the first is at {})",
                child.at,
                first.at
            );
        }
        collect_ids(child, by_id)?;
    }
    Ok(())
}

/// Builds objects, each id once.
struct Builder<'a> {
    by_id: HashMap<String, &'a Element>,
    built: HashMap<String, Rc<Object>>,
    /// The ids being built, to find a loop of references.
    building: Vec<String>,
}

impl Builder<'_> {
    /// The object of `element`, whose tag is `class`.
    fn object(&mut self, element: &Element, class: &str) -> Result<Object> {
        let plugin = match class {
            "scene" => "scene".to_string(),
            _ => element.required("type")?.to_string(),
        };
        let mut object = Object {
            class: class.to_string(),
            plugin,
            id: element.attribute("id").map(str::to_string),
            at: element.at.clone(),
            properties: Vec::new(),
            children: Vec::new(),
        };
        for child in &element.children {
            let name = child.attribute("name").map(str::to_string);
            let nested = match child.tag.as_str() {
                "ref" => Some(self.reference(child)?),
                tag if OBJECT_TAGS.contains(&tag) => Some(self.shared(child, tag)?),
                "spectrum" if child.attribute("type").is_some() => bail!(
                    "{}: spectrum plugins (`<spectrum type=…>`) are not supported: give the \
                     values as wavelength:value pairs",
                    child.at
                ),
                _ => None,
            };
            match (nested, name) {
                (Some(nested), Some(name)) => object.properties.push(Property {
                    name,
                    value: Value::Object(nested),
                    at: child.at.clone(),
                    read: Cell::new(false),
                }),
                (Some(nested), None) => object.children.push((nested, Cell::new(false))),
                (None, Some(name)) => object.properties.push(Property {
                    name,
                    value: value(child)?,
                    at: child.at.clone(),
                    read: Cell::new(false),
                }),
                (None, None) => bail!(
                    "{}: <{}> needs a `name` attribute, or is not a Mitsuba element",
                    child.at,
                    child.tag
                ),
            }
        }
        Ok(object)
    }

    /// The object of `element` (tag `class`), shared under its id if it has one.
    fn shared(&mut self, element: &Element, class: &str) -> Result<Rc<Object>> {
        match element.attribute("id") {
            Some(id) => self.by_name(id, &element.at),
            None => Ok(Rc::new(self.object(element, class)?)),
        }
    }

    /// The object a `<ref id>` names.
    fn reference(&mut self, element: &Element) -> Result<Rc<Object>> {
        let id = element.required("id")?;
        self.by_name(id, &element.at)
    }

    /// The object with `id`, built once; `at` is where it is asked for.
    fn by_name(&mut self, id: &str, at: &Location) -> Result<Rc<Object>> {
        if let Some(built) = self.built.get(id) {
            return Ok(Rc::clone(built));
        }
        let Some(&element) = self.by_id.get(id) else {
            bail!("{at}: <ref id=\"{id}\"> names no object of the scene");
        };
        if self.building.iter().any(|b| b == id) {
            bail!(
                "{at}: the object `{id}` refers to itself (through {})",
                self.building.join(" -> ")
            );
        }
        self.building.push(id.to_string());
        let built = self.object(element, &element.tag);
        self.building.pop();
        let built = Rc::new(built?);
        self.built.insert(id.to_string(), Rc::clone(&built));
        Ok(built)
    }
}

/// The value of a property element.
fn value(element: &Element) -> Result<Value> {
    let at = &element.at;
    let text = || element.required("value");
    Ok(match element.tag.as_str() {
        "integer" => Value::Integer(
            (text()?.trim().parse())
                .map_err(|_| anyhow!("{at}: `{}` is not an integer", text().unwrap_or("")))?,
        ),
        "float" => Value::Float(number(text()?, at)?),
        "boolean" => Value::Boolean(match text()?.trim() {
            "true" | "1" => true,
            "false" | "0" => false,
            other => bail!("{at}: `{other}` is not true or false"),
        }),
        "string" => Value::String(text()?.to_string()),
        "rgb" => Value::Rgb(colour(text()?, at)?),
        "srgb" => Value::Rgb(colour(text()?, at)?.map(srgb_to_linear)),
        "spectrum" => {
            if element.attribute("filename").is_some() {
                bail!(
                    "{at}: spectra from files are not supported yet: give wavelength:value pairs"
                );
            }
            Value::Spectrum(Spectrum::parse(text()?).map_err(|e| anyhow!("{at}: {e}"))?)
        }
        "vector" | "point" => Value::Vector(match element.attribute("value") {
            Some(v) => vector(v, at)?,
            None => {
                let axis = |name| element.attribute(name).map_or(Ok(0.0), |v| number(v, at));
                DVec3::new(axis("x")?, axis("y")?, axis("z")?)
            }
        }),
        "transform" => Value::Transform(parse_transform(element)?),
        "blackbody" => bail!("{at}: <blackbody> is not supported yet"),
        other => bail!(
            "{at}: <{other}> is not a Mitsuba property (integer, float, boolean, string, rgb, \
             srgb, spectrum, vector, point, transform) nor an object"
        ),
    })
}

/// One number (grey) or three, separated by commas and/or spaces.
fn colour(text: &str, at: &Location) -> Result<[f64; 3]> {
    match numbers(text, at)?.as_slice() {
        [grey] => Ok([*grey; 3]),
        [r, g, b] => Ok([*r, *g, *b]),
        _ => bail!("{at}: `{text}` is not one number or three"),
    }
}

/// The sRGB transfer function inverted.
fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::mitsuba::document::read;

    fn scene(text: &str) -> Result<Object> {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("s.xml");
        std::fs::write(&path, text).expect("writes");
        let (root, _) = read(&path, &[])?;
        objects(&root)
    }

    #[test]
    fn properties_nested_objects_and_references_are_typed_and_tracked() {
        let s = scene(
            r#"<scene version="3.0.0">
  <shape type="obj" id="box">
    <string name="filename" value="box.obj"/>
    <ref id="white"/>
    <transform name="to_world"><translate x="1"/></transform>
    <boolean name="face_normals" value="true"/>
  </shape>
  <bsdf type="diffuse" id="white"><rgb name="reflectance" value="0.5, 0.5 0.5"/></bsdf>
  <sensor type="perspective"><float name="fov" value="45"/><integer name="n" value="3"/></sensor>
</scene>"#,
        )
        .expect("builds");
        let shapes = s.children_of("shape");
        assert_eq!(shapes.len(), 1);
        let shape = &shapes[0];
        assert_eq!(shape.string("filename").expect("a string"), Some("box.obj"));
        assert!(shape.boolean("face_normals", false).expect("a boolean"));
        assert_eq!(
            shape.transform("to_world").expect("a transform").w_axis.x,
            1.0
        );
        let bsdf = &shape.children_of("bsdf")[0];
        assert_eq!(
            bsdf.id.as_deref(),
            Some("white"),
            "the reference is the object"
        );
        assert!(matches!(
            bsdf.property("reflectance").map(|p| &p.value),
            Some(Value::Rgb([0.5, 0.5, 0.5]))
        ));
        let sensor = &s.children_of("sensor")[0];
        assert_eq!(sensor.float("fov", 0.0).expect("a number"), 45.0);
        assert_eq!(
            sensor.unread().len(),
            1,
            "`n` was not read: {:?}",
            sensor.unread()
        );
        assert!(sensor.unread()[0].contains("`n`"));
    }

    #[test]
    fn references_to_nothing_loops_and_bad_values_are_errors_where_they_are() {
        for (text, expected) in [
            (
                r#"<scene version="3.0.0"><shape type="obj"><ref id="nope"/></shape></scene>"#,
                "names no object",
            ),
            (
                r#"<scene version="3.0.0"><texture type="a" id="x"><ref name="t" id="y"/></texture><texture type="b" id="y"><ref name="t" id="x"/></texture><shape type="obj"><ref id="x"/></shape></scene>"#,
                "refers to itself",
            ),
            (
                r#"<scene version="3.0.0"><bsdf type="a" id="x"/><bsdf type="b" id="x"/></scene>"#,
                "a second object with id",
            ),
            (
                r#"<scene version="3.0.0"><float name="a" value="1.5.2"/></scene>"#,
                "is not a number",
            ),
            (
                r#"<scene version="3.0.0"><rgb name="a" value="1 2"/></scene>"#,
                "one number or three",
            ),
            (
                r#"<scene version="3.0.0"><shape/></scene>"#,
                "needs a `type`",
            ),
            (
                r#"<scene version="3.0.0"><colour name="a" value="1"/></scene>"#,
                "not a Mitsuba property",
            ),
        ] {
            let error = format!("{:#}", scene(text).expect_err(text));
            assert!(
                error.contains(expected) && error.contains("s.xml:1:"),
                "{text}: {error}"
            );
        }
    }
}
