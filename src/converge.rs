//! Error against run time: progressive renders whose passes double the spp, measured after
//! every pass against a reference, or, without one, estimated from two independent halves.

use crate::compare::compare;
use crate::image::Image;
use crate::pipeline::{RenderSettings, film_for, render_samples};
use anyhow::{Context, Result, bail, ensure};
use serde::Serialize;
use std::time::Instant;
use wavepath_stages::sampling::rng::SamplerKind;
use wavepath_stages::world::World;

/// When a convergence run stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Budget {
    /// No pass starts once this much render time has been spent (the last pass can take as
    /// long as all before it, so a run may end at up to twice the budget).
    Seconds(f64),
    /// Stop at this many samples per pixel (the last pass is cut to reach it exactly).
    MaxSpp(u32),
}

/// What the error column of a row is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ErrorKind {
    /// Measured against a reference image.
    Reference,
    /// Estimated from the squared half-difference of the even and odd samples' means.
    HalfDifference,
}

/// One row of the convergence CSV: the state after one pass.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// The estimator's label ([`RenderSettings::estimator_label`]: its name, and its depth
    /// cap and children where it has them).
    pub estimator: String,
    /// The sampler's name.
    pub sampler: &'static str,
    /// What `rmse` and `relmse` are.
    pub error: ErrorKind,
    /// Render seconds since the start (comparison time excluded).
    pub seconds: f64,
    /// Seconds spent computing the errors so far (not in `seconds`).
    pub compare_seconds: f64,
    /// Samples per pixel so far.
    pub spp: u32,
    /// Paths traced so far.
    pub paths: u64,
    /// Rays traced so far (closest hit and shadow).
    pub rays: u64,
    /// √(mean squared error) over pixels and channels.
    pub rmse: f64,
    /// relMSE, as `wavepath compare` defines it.
    pub relmse: f64,
    /// 1 / (relMSE · seconds).
    pub efficiency: f64,
    /// The half-difference estimate of the relMSE, also when `error` is `reference` (to
    /// check the estimate against the true error).
    pub estimated_relmse: f64,
    /// The relMSE the film's per-pixel variance of the mean predicts (what the EXR's
    /// variance layer holds), against the reference if there is one, else against the
    /// film's own mean ([`crate::film::Film::variance_relmse`]).
    pub variance_relmse: f64,
}

/// The CSV header matching [`Row::csv`].
pub const CSV_HEADER: &str = "estimator,sampler,error,seconds,compare_seconds,spp,paths,rays,rmse,relmse,efficiency,estimated_relmse,variance_relmse";

impl Row {
    /// The row as one CSV line (no newline).
    pub fn csv(&self) -> String {
        let kind = match self.error {
            ErrorKind::Reference => "reference",
            ErrorKind::HalfDifference => "half-difference",
        };
        format!(
            "{},{},{kind},{:.6},{:.6},{},{},{},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e}",
            self.estimator,
            self.sampler,
            self.seconds,
            self.compare_seconds,
            self.spp,
            self.paths,
            self.rays,
            self.rmse,
            self.relmse,
            self.efficiency,
            self.estimated_relmse,
            self.variance_relmse
        )
    }
}

/// Reads back the rows of a CSV that `converge --csv` wrote (columns found by the header's
/// names, so files from before a column was added still read; a missing column reads as
/// NaN), for `wavepath plot`.
pub fn parse_csv(text: &str) -> Result<Vec<Row>> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().context("the CSV is empty")?;
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    let index = |name: &str| columns.iter().position(|c| *c == name);
    for required in ["estimator", "sampler", "error", "seconds", "spp", "relmse"] {
        ensure!(
            index(required).is_some(),
            "the CSV has no `{required}` column (not a `wavepath converge --csv` file?)"
        );
    }
    let mut rows = Vec::new();
    for (number, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let line_number = number + 1;
        let text = |name: &str| index(name).and_then(|i| fields.get(i).copied());
        let number_of = |name: &str| -> Result<f64> {
            match text(name) {
                Some(t) => t
                    .parse()
                    .with_context(|| format!("line {line_number}: `{name}` is not a number: {t}")),
                None => Ok(f64::NAN),
            }
        };
        let sampler = match text("sampler") {
            Some("independent") => SamplerKind::Independent.name(),
            Some("sobol") => SamplerKind::Sobol.name(),
            other => bail!("line {line_number}: unknown sampler {other:?}"),
        };
        let error = match text("error") {
            Some("reference") => ErrorKind::Reference,
            Some("half-difference") => ErrorKind::HalfDifference,
            other => bail!("line {line_number}: unknown error kind {other:?}"),
        };
        rows.push(Row {
            estimator: text("estimator").unwrap_or_default().to_string(),
            sampler,
            error,
            seconds: number_of("seconds")?,
            compare_seconds: number_of("compare_seconds")?,
            spp: number_of("spp")? as u32,
            paths: number_of("paths")? as u64,
            rays: number_of("rays")? as u64,
            rmse: number_of("rmse")?,
            relmse: number_of("relmse")?,
            efficiency: number_of("efficiency")?,
            estimated_relmse: number_of("estimated_relmse")?,
            variance_relmse: number_of("variance_relmse")?,
        });
    }
    ensure!(!rows.is_empty(), "the CSV has a header but no rows");
    Ok(rows)
}

/// The spp after each pass of a doubling schedule under `budget`'s spp cap: 1, 2, 4, …
pub fn next_spp(done: u32, budget: Budget) -> u32 {
    let doubled = done.saturating_mul(2).max(1);
    match budget {
        Budget::MaxSpp(max) => doubled.min(max),
        Budget::Seconds(_) => doubled,
    }
}

/// Renders `world` progressively with `settings` (its `spp` is ignored) until `budget` is
/// spent, calling `on_row` after every pass.
pub fn converge(
    world: &World,
    settings: &RenderSettings,
    reference: Option<&Image>,
    budget: Budget,
    mut on_row: impl FnMut(&Row),
) -> Result<Vec<Row>> {
    let mut film = film_for(world, settings, true);
    let (mut seconds, mut compare_seconds, mut rays) = (0.0, 0.0, 0);
    let mut spp = 0;
    let mut rows = Vec::new();
    loop {
        let done = match budget {
            Budget::Seconds(limit) => seconds >= limit,
            Budget::MaxSpp(max) => spp >= max,
        };
        if done {
            break;
        }
        let next = next_spp(spp, budget);
        let run = render_samples(world, settings, &mut film, spp..next, |_, _| {
            std::ops::ControlFlow::Continue(())
        })?;
        seconds += run.seconds;
        rays += run.profile.rays();
        spp = next;

        let start = Instant::now();
        // With one sample per pixel the odd half is empty: no estimate yet.
        let estimate = film.half_difference();
        let variance_relmse = film.variance_relmse(reference)?;
        let (error, rmse, relmse) = match reference {
            Some(reference) => {
                let c = compare(&film.mean(), reference)?;
                (ErrorKind::Reference, c.rmse, c.relmse)
            }
            None => (
                ErrorKind::HalfDifference,
                estimate.map_or(f64::NAN, |e| e.rmse),
                estimate.map_or(f64::NAN, |e| e.relmse),
            ),
        };
        compare_seconds += start.elapsed().as_secs_f64();
        let row = Row {
            estimator: settings.estimator_label(),
            sampler: settings.sampler.name(),
            error,
            seconds,
            compare_seconds,
            spp,
            paths: u64::from(film.width) * u64::from(film.height) * u64::from(spp),
            rays,
            rmse,
            relmse,
            efficiency: 1.0 / (relmse * seconds),
            estimated_relmse: estimate.map_or(f64::NAN, |e| e.relmse),
            variance_relmse,
        };
        on_row(&row);
        rows.push(row);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_double_and_stop_at_the_spp_cap() {
        let mut spp = 0;
        let mut schedule = Vec::new();
        while spp < 20 {
            spp = next_spp(spp, Budget::MaxSpp(20));
            schedule.push(spp);
        }
        assert_eq!(schedule, [1, 2, 4, 8, 16, 20]);
    }

    #[test]
    fn a_written_csv_reads_back_and_older_columns_suffice() {
        let row = Row {
            estimator: "lecture:3".into(),
            sampler: "sobol",
            error: ErrorKind::HalfDifference,
            seconds: 1.5,
            compare_seconds: 0.25,
            spp: 64,
            paths: 4096,
            rays: 12345,
            rmse: 0.125,
            relmse: 0.0625,
            efficiency: 10.0,
            estimated_relmse: 0.5,
            variance_relmse: 0.75,
        };
        let text = format!("{CSV_HEADER}\n{}\n", row.csv());
        let back = &parse_csv(&text).expect("reads")[0];
        assert_eq!(back.csv(), row.csv());
        // A CSV from before `variance_relmse` existed.
        let old_header = CSV_HEADER.trim_end_matches(",variance_relmse");
        let old_line = row
            .csv()
            .rsplit_once(',')
            .expect("has columns")
            .0
            .to_string();
        let old = &parse_csv(&format!("{old_header}\n{old_line}\n")).expect("reads")[0];
        assert_eq!((old.spp, old.relmse), (64, 0.0625));
        assert!(old.variance_relmse.is_nan());
        assert!(parse_csv("a,b\n1,2\n").is_err());
        assert!(parse_csv(&format!("{CSV_HEADER}\n")).is_err());
    }
}
