//! Mitsuba's XML scene format: the reading of its files ([`document`]: includes, defaults,
//! `$` parameters, the names of old versions), of its transforms ([`transform`]) and of its
//! spectra ([`spectrum`], as its RGB variants turn them into colours); a document's plugins
//! as typed objects with references resolved ([`objects`]).
//! [`convert`] makes a scene of the plugins wavepath renders so far and refuses the rest,
//! naming each and where it is.

pub mod convert;
pub mod document;
pub mod objects;
pub mod spectrum;
pub mod transform;
