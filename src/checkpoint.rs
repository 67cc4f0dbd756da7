//! Renders that survive being stopped: periodic atomic checkpoints of the film's whole
//! state, resuming from one, and stopping cleanly when asked (SIGINT/SIGTERM).
//!
//! A checkpoint is the same EXR file as the output ([`FilmState`]), holding sample indices
//! `A..k` of every pixel, where `A` is the render's first sample. Resuming renders `k..B` on
//! top of it. The random numbers are keyed by sample index and the film's radiance sums are
//! exact, and its f64 second moments are added in sample order in both cases, so the
//! resumed film has the bits of an uninterrupted render of `A..B`.

use crate::film::Film;
use crate::film::file::{FilmIdentity, format_ranges, write_film};
use crate::film::pixel_sums::PixelSumsMut;
use crate::film::reading::{FilmHeader, read_rows};
use crate::pipeline::{PassProgress, SampleRun, film_for, render_samples};
use crate::prepare::Prepared;
use anyhow::{Context, Result, bail};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Where and how often to checkpoint.
#[derive(Clone, Debug)]
pub struct CheckpointPlan {
    /// The checkpoint file, if any.
    pub path: Option<PathBuf>,
    /// Time between checkpoints (one is also written at the end, and when stopped).
    pub every: Duration,
    /// Continue from `path` if it exists.
    pub resume: bool,
    /// Replace an existing checkpoint at `path` instead of refusing to (without `resume`).
    pub restart: bool,
}

/// What a checkpointed render did.
pub struct CheckpointedRender {
    /// What rendering cost (this process's part only).
    pub cost: SampleRun,
    /// The film: its sums, in the tiles the render used (written as they are, without a
    /// row-major copy: at 1920×1080 that would be 300 MB more).
    pub film: Film,
    /// The sample indices of every pixel the film holds.
    pub held: std::ops::Range<u32>,
    /// The sample indices the render was asked for: more than `held` when stopped.
    pub requested: std::ops::Range<u32>,
    /// The sample index resumed from, when a checkpoint was resumed.
    pub resumed_from: Option<u32>,
    /// True when `stop` ended the render before the last sample.
    pub stopped: bool,
    /// Checkpoints written.
    pub checkpoints: u32,
}

impl CheckpointedRender {
    /// Samples per pixel the film holds.
    pub fn spp(&self) -> u64 {
        u64::from(self.held.end - self.held.start)
    }
}

/// Renders `prepared` (sample indices `first_sample .. first_sample + spp` of every pixel),
/// resuming and checkpointing as `plan` says, and stopping at the end of the pass during
/// which `stop` became true. `note` hears what happens (resumed from where, checkpoints).
/// A checkpoint that cannot be written ends the render with an error; the last good one
/// is left as it was.
pub fn render_checkpointed(
    prepared: &Prepared,
    identity: &FilmIdentity,
    plan: &CheckpointPlan,
    stop: &AtomicBool,
    mut on_pass: impl FnMut(PassProgress),
    mut note: impl FnMut(&str),
) -> Result<CheckpointedRender> {
    let (world, settings) = (&prepared.world, &prepared.settings);
    let target_start = settings.first_sample;
    let target_end = target_start
        .checked_add(settings.spp)
        .context("the sample range ends beyond 2^32 - 1")?;
    let mut start = target_start;
    let mut resumed_from = None;
    // The checkpoint's header is checked first; its rows then go straight into the film,
    // one scan-line block at a time, so that resuming costs what a render does (a whole
    // decoded file beside the film cost 1.86 times as much; BENCHMARKS.md, "Peak memory").
    let mut checkpoint = None;
    if let Some(path) = plan
        .path
        .as_deref()
        .filter(|_| !plan.resume && !plan.restart)
    {
        refuse_to_replace(path, identity, target_start..target_end)?;
    }
    if let Some(path) = plan.path.as_deref().filter(|_| plan.resume) {
        if path.exists() {
            let header = FilmHeader::read(path)?;
            start = resumable_end(&header, identity, path, target_start..target_end)?;
            checkpoint = Some((path, header));
        } else {
            note(&format!(
                "no checkpoint at {} yet: starting from sample {target_start}",
                path.display()
            ));
        }
    }
    let mut film = film_for(world, settings, false);
    if let Some((path, header)) = checkpoint {
        load_checkpoint(path, &header, &mut film)?;
        resumed_from = Some(start);
        note(&format!(
            "resuming from {}: it holds sample indices {}..{start}",
            path.display(),
            target_start
        ));
    }

    let mut checkpoints = 0;
    let mut write_error = None;
    let mut last_checkpoint = Instant::now();
    let run = render_samples(world, settings, &mut film, start..target_end, |p, film| {
        on_pass(p);
        if stop.load(Ordering::Relaxed) {
            return ControlFlow::Break(());
        }
        if let Some(path) = &plan.path
            && last_checkpoint.elapsed() >= plan.every
            && p.next_sample < target_end
        {
            let held = target_start..p.next_sample;
            if let Err(e) = write_checkpoint(film, identity, held, target_end, path) {
                write_error = Some(e);
                return ControlFlow::Break(());
            }
            checkpoints += 1;
            last_checkpoint = Instant::now();
        }
        ControlFlow::Continue(())
    })?;
    if let Some(e) = write_error {
        return Err(e);
    }
    let next = run.next_sample;
    if next == target_start {
        bail!("stopped before the first pass finished: nothing to write");
    }
    let held = target_start..next;
    if let Some(path) = &plan.path {
        write_checkpoint(&film, identity, held.clone(), target_end, path)?;
        checkpoints += 1;
    }
    Ok(CheckpointedRender {
        cost: run,
        film,
        held,
        requested: target_start..target_end,
        resumed_from,
        stopped: next < target_end,
        checkpoints,
    })
}

/// Puts the sums of the checkpoint at `path`, whose header is `header`, into `film` (new,
/// of the checkpoint's resolution), row by row.
fn load_checkpoint(path: &Path, header: &FilmHeader, film: &mut Film) -> Result<()> {
    let checkpoint = || format!("checkpoint {}", path.display());
    if (film.width, film.height) != (header.width, header.height) {
        bail!(
            "{} is {}x{} but this render is {}x{}",
            checkpoint(),
            header.width,
            header.height,
            film.width,
            film.height
        );
    }
    let read = read_rows(path, |y, row| {
        film.update_row(y, |x, sum, sum_sq, count| {
            let stored = &row[x as usize];
            (*sum, *sum_sq, *count) = (stored.sum, stored.sum_sq, stored.count);
        });
        Ok(())
    })
    .with_context(checkpoint)?;
    if read != *header {
        bail!("{} changed while it was read", checkpoint());
    }
    // The count of dropped samples is kept for the whole film; any tile may hold it.
    if let Some(tile) = film.tiles.first_mut() {
        tile.dropped = header.dropped;
    }
    Ok(())
}

/// Checks that the checkpoint whose header is `state` (read from `path`) can be continued
/// into the render of sample indices `target` with `identity`, and returns the sample
/// index to continue from.
fn resumable_end(
    state: &FilmHeader,
    identity: &FilmIdentity,
    path: &Path,
    target: std::ops::Range<u32>,
) -> Result<u32> {
    identity.check_same(&state.identity, &format!("checkpoint {}", path.display()))?;
    let checkpoint = path.display();
    match state.ranges.as_slice() {
        [held] if held.start == target.start && held.end <= target.end => Ok(held.end),
        [held] if held.start != target.start => bail!(
            "checkpoint {checkpoint} starts at sample index {} but this render at {}: a \
             checkpoint continues only the render that starts where it starts",
            held.start,
            target.start
        ),
        [held] => bail!(
            "checkpoint {checkpoint} already holds sample indices {}..{}, more than this \
             render's {}..{}: ask for at least {} spp, or take the checkpoint as the image",
            held.start,
            held.end,
            target.start,
            target.end,
            held.end - held.start
        ),
        _ => bail!(
            "checkpoint {checkpoint} holds several sample ranges ({}), as a merge does: only \
             a render's own checkpoint can be continued",
            format_ranges(&state.ranges)
        ),
    }
}

/// Refuses to start a render whose first checkpoint would replace the existing one at
/// `path` (a render re-run without `--resume` would lose it after one interval), saying
/// whether it could be continued.
fn refuse_to_replace(
    path: &Path,
    identity: &FilmIdentity,
    target: std::ops::Range<u32>,
) -> Result<()> {
    if !path.exists() {
        return Ok(());
    }
    let start = target.start;
    let continuable = FilmHeader::read(path)
        .ok()
        .and_then(|header| resumable_end(&header, identity, path, target).ok());
    match continuable {
        Some(end) => bail!(
            "checkpoint {} already holds sample indices {}..{end} of this render: add \
             --resume to continue it, or --restart to start over and replace it",
            path.display(),
            start
        ),
        None => bail!(
            "{} exists and is not a checkpoint this render can continue: choose another \
             --checkpoint, or --restart to replace it",
            path.display()
        ),
    }
}

/// Writes `film`, holding sample indices `held` of a render asked for `held.start..end`,
/// as the checkpoint at `path`.
fn write_checkpoint(
    film: &Film,
    identity: &FilmIdentity,
    held: std::ops::Range<u32>,
    end: u32,
    path: &Path,
) -> Result<()> {
    let requested = held.start..end;
    write_film(film, identity, &[held], &[requested], path).with_context(|| {
        format!(
            "checkpoint {} not written (the last good one, if any, is kept)",
            path.display()
        )
    })
}
