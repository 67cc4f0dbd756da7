//! `<transform>` elements as Mitsuba 3 composes them (`parse_transform_node` in its
//! `src/core/parser.cpp`): each of `translate`, `rotate` (axis and angle in degrees),
//! `scale`, `lookat` and `matrix` (row-major, 16 or 9 values) multiplies the transform so
//! far from the left, so they apply in the order written. In f64, as Mitsuba does.

use super::document::{Element, Location};
use anyhow::{Result, bail};
use glam::{DMat3, DMat4, DVec3, DVec4};

/// The transform that `element` (a `<transform>`) describes.
pub fn parse_transform(element: &Element) -> Result<DMat4> {
    let mut transform = DMat4::IDENTITY;
    for op in &element.children {
        let at = &op.at;
        let step = match op.tag.as_str() {
            "translate" => DMat4::from_translation(xyz(op, 0.0)?),
            "scale" => DMat4::from_scale(match op.attribute("value") {
                Some(uniform) => DVec3::splat(number(uniform, at)?),
                None => xyz(op, 1.0)?,
            }),
            "rotate" => {
                let axis = xyz(op, 0.0)?;
                if axis == DVec3::ZERO {
                    bail!("{at}: the rotation axis cannot be zero");
                }
                let angle = number(op.required("angle")?, at)?;
                DMat4::from_axis_angle(axis.normalize(), angle.to_radians())
            }
            "lookat" => look_at(op)?,
            "matrix" => matrix(op)?,
            other => bail!(
                "{at}: <{other}> in a <transform>: expected translate, rotate, scale, lookat or matrix"
            ),
        };
        transform = step * transform;
    }
    Ok(transform)
}

/// A vector from `x`, `y`, `z` attributes (missing ones `default`), or from `value`.
fn xyz(op: &Element, default: f64) -> Result<DVec3> {
    if let Some(value) = op.attribute("value") {
        return vector(value, &op.at);
    }
    let mut v = DVec3::splat(default);
    for (slot, name) in ["x", "y", "z"].iter().enumerate() {
        if let Some(text) = op.attribute(name) {
            v[slot] = number(text, &op.at)?;
        }
    }
    Ok(v)
}

/// Mitsuba's `look_at`: the camera (or object) at `origin` looking at `target`, its local
/// +z along the view, +y towards `up`, +x to the left (`up` × view).
fn look_at(op: &Element) -> Result<DMat4> {
    let at = &op.at;
    let origin = vector(op.required("origin")?, at)?;
    let target = vector(op.required("target")?, at)?;
    let dir = (target - origin).normalize();
    let up = match op.attribute("up") {
        Some(text) if vector(text, at)? != DVec3::ZERO => vector(text, at)?,
        // No up vector: the first of the basis Mitsuba's `coordinate_system` builds (Duff et al.
        // 2017, as glam's pair).
        _ => dir.any_orthonormal_pair().0,
    };
    let left = up.cross(dir).normalize();
    let new_up = dir.cross(left);
    let m = DMat4::from_cols(
        left.extend(0.0),
        new_up.extend(0.0),
        dir.extend(0.0),
        origin.extend(1.0),
    );
    if !m.is_finite() {
        bail!("{at}: invalid lookat (origin equals target, or up is along the view)");
    }
    Ok(m)
}

/// A row-major matrix of 16 values, or of 9 (a linear map).
fn matrix(op: &Element) -> Result<DMat4> {
    let at = &op.at;
    let values = numbers(op.required("value")?, at)?;
    match values.len() {
        16 => Ok(DMat4::from_cols_array(&values.try_into().unwrap_or([0.0; 16])).transpose()),
        9 => {
            let linear = DMat3::from_cols_array(&values.try_into().unwrap_or([0.0; 9]));
            Ok(DMat4::from_mat3(linear.transpose()))
        }
        n => bail!("{at}: a matrix has 16 or 9 values, not {n}"),
    }
}

/// Three numbers separated by commas and/or spaces.
pub fn vector(text: &str, at: &Location) -> Result<DVec3> {
    match numbers(text, at)?.as_slice() {
        [x, y, z] => Ok(DVec3::new(*x, *y, *z)),
        _ => bail!("{at}: `{text}` is not three numbers"),
    }
}

/// Numbers separated by commas and/or spaces.
pub fn numbers(text: &str, at: &Location) -> Result<Vec<f64>> {
    text.split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .map(|t| number(t, at))
        .collect()
}

/// A number, or an error naming the text and where it is.
pub fn number(text: &str, at: &Location) -> Result<f64> {
    text.trim()
        .parse()
        .map_err(|_| anyhow::anyhow!("{at}: `{text}` is not a number"))
}

/// `point` transformed by `m` (with the projective divide).
pub fn transform_point(m: &DMat4, point: DVec3) -> DVec3 {
    let p = *m * DVec4::new(point.x, point.y, point.z, 1.0);
    p.truncate() / p.w
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;
    use std::sync::Arc;

    fn op(tag: &str, attributes: &[(&str, &str)]) -> Element {
        Element {
            tag: tag.to_string(),
            attributes: (attributes.iter())
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
            children: Vec::new(),
            at: Location {
                file: Arc::new(PathBuf::from("t.xml")),
                line: 1,
                column: 1,
            },
        }
    }

    fn transform(ops: Vec<Element>) -> DMat4 {
        let mut element = op("transform", &[]);
        element.children = ops;
        parse_transform(&element).expect("parses")
    }

    #[test]
    fn operations_apply_in_the_order_written() {
        // Scale by 2, then translate by x = 1: the origin goes to (1, 0, 0), (1, 0, 0) to (3, 0, 0).
        let m = transform(vec![
            op("scale", &[("value", "2")]),
            op("translate", &[("x", "1")]),
        ]);
        assert_eq!(transform_point(&m, DVec3::ZERO), DVec3::new(1.0, 0.0, 0.0));
        assert_eq!(transform_point(&m, DVec3::X), DVec3::new(3.0, 0.0, 0.0));
        // A quarter turn about z takes x to y.
        let r = transform(vec![op("rotate", &[("z", "1"), ("angle", "90")])]);
        assert!((transform_point(&r, DVec3::X) - DVec3::Y).length() < 1e-12);
        // A row-major matrix: its last column is the translation.
        let t = transform(vec![op(
            "matrix",
            &[("value", "1 0 0 5  0 1 0 6  0 0 1 7  0 0 0 1")],
        )]);
        assert_eq!(transform_point(&t, DVec3::ZERO), DVec3::new(5.0, 6.0, 7.0));
    }

    #[test]
    fn lookat_puts_the_view_on_local_z_and_left_on_local_x() {
        let m = transform(vec![op(
            "lookat",
            &[("origin", "0, 0, 5"), ("target", "0 0 0"), ("up", "0,1,0")],
        )]);
        assert_eq!(transform_point(&m, DVec3::ZERO), DVec3::new(0.0, 0.0, 5.0));
        let towards = m.transform_vector3(DVec3::Z);
        assert!((towards - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
        // Looking down −z with y up, the camera's left is −x.
        let left = m.transform_vector3(DVec3::X);
        assert!((left - DVec3::new(-1.0, 0.0, 0.0)).length() < 1e-12);
    }

    #[test]
    fn bad_transforms_say_where_and_why() {
        let mut element = op("transform", &[]);
        for (bad, expected) in [
            (op("rotate", &[("angle", "30")]), "axis cannot be zero"),
            (op("matrix", &[("value", "1 2 3")]), "16 or 9 values"),
            (op("translate", &[("x", "one")]), "`one` is not a number"),
            (op("shear", &[]), "<shear> in a <transform>"),
            (
                op("lookat", &[("origin", "0 0 0"), ("target", "0 0 0")]),
                "invalid lookat",
            ),
        ] {
            element.children = vec![bad];
            let error = format!("{:#}", parse_transform(&element).expect_err(expected));
            assert!(
                error.contains(expected) && error.contains("t.xml:1:1"),
                "{error}"
            );
        }
    }
}
