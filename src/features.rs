//! What a scene's pipeline leaves out, and why: the stages that do not run and the kernel
//! branches compiled out for the features the scene lacks. Only what is really left out is
//! listed (a branch that still runs, only skipped per ray, is not).

use serde::Serialize;
use wavepath_stages::world::World;

/// A stage or kernel feature the scene's pipeline does without.
#[derive(Clone, Debug, Serialize, PartialEq, Eq)]
pub struct LeftOut {
    /// The stage or feature.
    pub stage: &'static str,
    /// Why the scene does not need it.
    pub reason: &'static str,
}

/// Everything `world`'s pipeline leaves out.
pub fn left_out(world: &World) -> Vec<LeftOut> {
    let mut out = Vec::new();
    if world.environment.is_none() {
        out.push(LeftOut {
            stage: "escape",
            reason: "no environment light: rays that leave the scene just end",
        });
        out.push(LeftOut {
            stage: "shade: environment light samples",
            reason: "no environment light (branch compiled out)",
        });
    }
    if world.texcoords.is_none() {
        out.push(LeftOut {
            stage: "shade: texture lookups",
            reason: "no textured material (branch compiled out, no texture coordinates kept)",
        });
    }
    if world.shading_normals.is_none() {
        out.push(LeftOut {
            stage: "shade: smooth shading",
            reason: "no vertex normals (branch compiled out)",
        });
    }
    out
}
