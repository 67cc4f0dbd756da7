//! Mitsuba's XML scene format: the reading of its files ([`document`]: includes, defaults,
//! `$` parameters, the names of old versions), of its transforms ([`transform`]) and of its
//! spectra ([`spectrum`], as its RGB variants turn them into colours); a document's plugins
//! as typed objects with references resolved ([`objects`]).
//! Turning the plugins of a document into a scene is the next layer; until it is there,
//! `wavepath render` opens `scene.toml` scenes and bare OBJ files only.

pub mod document;
pub mod objects;
pub mod spectrum;
pub mod transform;
