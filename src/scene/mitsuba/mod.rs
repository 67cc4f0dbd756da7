//! Mitsuba's XML scene format: the reading of its files ([`document`]: includes, defaults,
//! `$` parameters, the names of old versions) and of its transforms ([`transform`]).
//! Turning the plugins of a document into a scene is the next layer; until it is there,
//! `wavepath render` opens `scene.toml` scenes and bare OBJ files only.

pub mod document;
pub mod transform;
