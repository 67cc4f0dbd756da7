//! What a surface does to light: the BSDFs ([`bsdf`]), their microfacet and Fresnel terms
//! ([`microfacet`]), and the textures that vary them across a surface ([`texture`]).

pub mod bsdf;
pub mod microfacet;
pub mod texture;
