//! What several commands share: argument parsers, output-path checks and the scene loading
//! spinner.

use anyhow::{Result, bail};
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use indicatif::{ProgressBar, ProgressFinish};
use std::ffi::OsStr;
use std::marker::PhantomData;
use std::path::Path;
use wavepath::image::Image;
use wavepath::pipeline::PipelineKind;
use wavepath::prepare::{Overrides, Prepared, prepare};
use wavepath_stages::accel::tracer::BvhKind;
use wavepath_stages::estimator::EstimatorKind;
use wavepath_stages::named::Named;
use wavepath_stages::sampling::rng::SamplerKind;

/// A choice the command line takes by name ([`Named`]), as `--help` lists its values.
pub trait HelpListed: Named {
    /// The value as `--help` lists it: its name, and for some a line of help or an older
    /// spelling still accepted.
    fn possible_value(self) -> PossibleValue {
        PossibleValue::new(self.name())
    }
}

impl HelpListed for EstimatorKind {}
impl HelpListed for SamplerKind {}
impl HelpListed for PipelineKind {}

impl HelpListed for BvhKind {
    fn possible_value(self) -> PossibleValue {
        let value = PossibleValue::new(self.name());
        match self {
            BvhKind::Bvh8 => value.help(
                "wavepath's own 8-wide BVH: 8-lane node tests, leaves of up to 8 triangles in \
                 4-lane packets",
            ),
            // `wide` was this layout's name before wavepath had an 8-wide BVH of its own.
            BvhKind::Cwbvh => value
                .help("obvhs's compressed 8-wide BVH, one triangle test at a time")
                .alias("wide"),
            BvhKind::Binary => value.help("obvhs's binary BVH"),
        }
    }
}

/// The value parser of a [`Named`] argument: `value_parser = named::<BvhKind>()`.
pub fn named<T: HelpListed>() -> NamedParser<T> {
    NamedParser(PhantomData)
}

/// Parses a [`Named`] value, with its names as the possible values `--help` shows and an
/// unknown name refused as clap refuses any value outside its list.
#[derive(Clone)]
pub struct NamedParser<T>(PhantomData<fn() -> T>);

impl<T: HelpListed> TypedValueParser for NamedParser<T> {
    type Value = T;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &OsStr,
    ) -> Result<T, clap::Error> {
        // A value that is not UTF-8 is reported as an unknown name, not as bad UTF-8, as
        // clap reports it for its own enums.
        let text = value.to_string_lossy();
        let names = PossibleValuesParser::new(T::ALL.iter().map(|k| k.possible_value()));
        // clap's own message for a name not in the list, with the nearest name suggested.
        let name = names.parse_ref(cmd, arg, OsStr::new(text.as_ref()))?;
        let ignore_case = arg.is_some_and(clap::Arg::is_ignore_case_set);
        T::ALL
            .iter()
            .copied()
            .find(|k| k.possible_value().matches(&name, ignore_case))
            .ok_or_else(|| clap::Error::new(clap::error::ErrorKind::InvalidValue).with_cmd(cmd))
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(T::ALL.iter().map(|k| k.possible_value())))
    }
}

/// Most worker threads a command starts: far more than any machine's cores, and few
/// enough to start (100 000 aborted the process while spawning them).
const MAX_THREADS: usize = 1024;

/// A thread count, 1 to [`MAX_THREADS`], for `--threads`.
pub fn parse_threads(text: &str) -> Result<usize, String> {
    let n: usize = text.parse().map_err(|e| format!("{e}"))?;
    if (1..=MAX_THREADS).contains(&n) {
        Ok(n)
    } else {
        Err(format!("must be 1 to {MAX_THREADS}"))
    }
}

/// `A..B`, for `render --sample-range`.
pub fn parse_sample_range(text: &str) -> Result<(u32, u32), String> {
    let (a, b) = text
        .split_once("..")
        .ok_or_else(|| format!("`{text}` is not a range A..B"))?;
    let index = |s: &str| {
        s.parse::<u32>()
            .map_err(|_| format!("`{s}` in `{text}` is not a sample index"))
    };
    let (a, b) = (index(a)?, index(b)?);
    if a >= b {
        return Err(format!("the range {text} is empty (A must be below B)"));
    }
    Ok((a, b))
}

/// Refuses a reference of another size than the camera's image, before the render starts
/// rather than after it has run.
pub fn fits_reference(reference: &Image, camera: &wavepath_stages::camera::Camera) -> Result<()> {
    let (w, h) = (camera.width(), camera.height());
    if (reference.width, reference.height) != (w, h) {
        bail!(
            "the reference is {}x{} but the render is {w}x{h}",
            reference.width,
            reference.height
        );
    }
    Ok(())
}

/// Refuses an output path that does not end in `.exr`: the file is an EXR whatever its
/// name, and its PNG preview is written beside it with the extension replaced, so
/// `--out image.png` would have the preview overwrite the EXR.
pub fn exr_path(path: &Path, flag: &str) -> Result<()> {
    let exr = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    if !exr {
        bail!(
            "{flag} {} must end in .exr (an OpenEXR file)",
            path.display()
        );
    }
    Ok(())
}

/// [`prepare`], with a spinner on a terminal's stderr while the scene loads and its BVH is
/// built (seconds for a million triangles, which would otherwise pass in silence) and the
/// scene's warnings printed above it.
pub fn prepare_showing_progress(scene: &Path, overrides: &Overrides) -> Result<Prepared> {
    // Cleared however `prepare` ends, an error included.
    let spinner = ProgressBar::new_spinner().with_finish(ProgressFinish::AndClear);
    spinner.set_message(format!("loading {} and building its BVH", scene.display()));
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    prepare(scene, overrides, |w| {
        spinner.suspend(|| eprintln!("warning: {w}"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every value's name reads back as that value, through `FromStr` and through the
    /// command line's parser, and an unknown name is refused by both.
    fn names_read_back<T>()
    where
        T: HelpListed + std::str::FromStr<Err = String> + PartialEq + std::fmt::Debug,
    {
        let cmd = clap::Command::new("test");
        for &kind in T::ALL {
            assert_eq!(kind.name().parse::<T>(), Ok(kind));
            let parsed = named::<T>().parse_ref(&cmd, None, OsStr::new(kind.name()));
            assert_eq!(parsed.ok(), Some(kind));
        }
        assert!("no-such-name".parse::<T>().is_err());
        let unknown = named::<T>().parse_ref(&cmd, None, OsStr::new("no-such-name"));
        assert!(unknown.is_err());
    }

    #[test]
    fn every_name_reads_back_as_its_value() {
        names_read_back::<EstimatorKind>();
        names_read_back::<SamplerKind>();
        names_read_back::<PipelineKind>();
        names_read_back::<BvhKind>();
    }

    #[test]
    fn wide_still_names_cwbvh() {
        let cmd = clap::Command::new("test");
        let parsed = named::<BvhKind>().parse_ref(&cmd, None, OsStr::new("wide"));
        assert_eq!(parsed.ok(), Some(BvhKind::Cwbvh));
    }
}
