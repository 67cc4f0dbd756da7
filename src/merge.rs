//! Adding up the shards of a render made on several machines (`wavepath merge`).
//!
//! What is guaranteed: the merged radiance sums and counts are exactly those of one process
//! rendering all the parts' sample indices (the sums are exact, [`ExactSum`]), so the mean
//! (`R`, `G`, `B`) and `count` layers are bit-identical to the single-process render's. The
//! second moments are f64 sums, added part by part in sample order; one process adds the
//! same samples in one running sum, so the two agree to f64 rounding (each is within
//! (n − 1)·2⁻⁵³·Σx² of the exact sum for n samples) but not always in the last bits: the
//! variance layer is equal to that accuracy.
//!
//! [`ExactSum`]: wavepath_stages::film::exact_sum::ExactSum

use crate::film::file::{FilmState, format_ranges};
use crate::film::pixel_sums::PixelSumsMut;
use crate::film::reading::{FilmHeader, read_rows};
use anyhow::{Result, bail};
use std::ops::Range;
use std::path::PathBuf;

/// What a merge lets through that it refuses by default.
#[derive(Clone, Copy, Debug, Default)]
pub struct Leniency {
    /// Sample indices between the lowest and the highest that no part holds.
    pub gaps: bool,
    /// Parts that hold fewer samples than they were asked for (stopped by a signal).
    pub partial: bool,
}

/// Adds the parts at the given paths, whose headers are given (read first, so that every
/// refusal comes before any pixel is decoded: [`check`]). The parts are then read one at a
/// time, a scan-line block at a time, into the merged film: a merge holds one film
/// whatever the number of parts.
pub fn merge(parts: &[(PathBuf, FilmHeader)], leniency: Leniency) -> Result<FilmState> {
    check(parts, leniency)?;
    // Parts in the order of their first sample index, so that the f64 second moments are
    // added in sample order.
    let mut order: Vec<usize> = (0..parts.len()).collect();
    order.sort_by_key(|&i| parts[i].1.ranges.first().map(|r| r.start));
    let first = &parts[order[0]].1;
    crate::prepare::film_fits(first.width, first.height)?;
    let held = parts
        .iter()
        .flat_map(|(_, part)| part.ranges.iter().cloned());
    let requested = parts
        .iter()
        .flat_map(|(_, part)| part.requested.iter().cloned());
    let mut merged = FilmState::empty(
        first.width,
        first.height,
        first.identity.clone(),
        union(held),
        union(requested),
    );
    merged.dropped = parts.iter().map(|(_, part)| part.dropped).sum();
    for &i in &order {
        let (path, header) = &parts[i];
        let mut overflow = false;
        let read = read_rows(path, |y, row| {
            merged.update_row(y, |x, sum, sum_sq, count| {
                let part = &row[x as usize];
                for c in 0..3 {
                    sum[c].add(&part.sum[c]);
                    sum_sq[c] += part.sum_sq[c];
                }
                match count.checked_add(part.count) {
                    Some(total) => *count = total,
                    None => overflow = true,
                }
            });
            Ok(())
        })?;
        if overflow {
            bail!("more than 2^32 - 1 samples in a pixel");
        }
        if read != *header {
            bail!("{} changed while it was merged", path.display());
        }
    }
    Ok(merged)
}

/// Refuses parts that cannot be added: of another scene or settings, of another
/// resolution, holding overlapping sample indices, leaving indices out (unless
/// `leniency.gaps`), or stopped before their last sample (unless `leniency.partial`).
pub fn check(parts: &[(PathBuf, FilmHeader)], leniency: Leniency) -> Result<()> {
    let Some((first_path, first)) = parts.first() else {
        bail!("no parts to merge");
    };
    for (path, part) in &parts[1..] {
        first.identity.check_same(
            &part.identity,
            &format!("{} (against {})", path.display(), first_path.display()),
        )?;
        if (part.width, part.height) != (first.width, first.height) {
            bail!(
                "{} is {}x{} but {} is {}x{}",
                path.display(),
                part.width,
                part.height,
                first_path.display(),
                first.width,
                first.height
            );
        }
    }
    if !leniency.partial
        && let Some((path, part)) = parts.iter().find(|(_, part)| part.stopped_early())
    {
        bail!(
            "{} holds sample indices {} of the {} it was asked for: its render was stopped \
             before the end (resume it with the same command and --resume, or pass \
             --allow-partial to merge what it holds)",
            path.display(),
            format_ranges(&part.ranges),
            format_ranges(&part.requested)
        );
    }
    let mut ranges: Vec<(Range<u32>, usize)> = parts
        .iter()
        .enumerate()
        .flat_map(|(i, (_, part))| part.ranges.iter().map(move |r| (r.clone(), i)))
        .collect();
    ranges.sort_by_key(|(r, _)| (r.start, r.end));
    for pair in ranges.windows(2) {
        let ((a, i), (b, j)) = (&pair[0], &pair[1]);
        if a.end > b.start {
            bail!(
                "{} holds sample indices {}..{} and {} holds {}..{}: they overlap, so their \
                 samples would be counted twice",
                parts[*i].0.display(),
                a.start,
                a.end,
                parts[*j].0.display(),
                b.start,
                b.end
            );
        }
        if a.end < b.start && !leniency.gaps {
            bail!(
                "no part holds sample indices {}..{} (between {} and {}); --allow-gaps \
                 merges anyway",
                a.end,
                b.start,
                parts[*i].0.display(),
                parts[*j].0.display()
            );
        }
    }
    Ok(())
}

/// The union of `ranges` (of several parts), sorted and coalesced.
fn union(ranges: impl Iterator<Item = Range<u32>>) -> Vec<Range<u32>> {
    let mut sorted: Vec<Range<u32>> = ranges.collect();
    sorted.sort_by_key(|r| (r.start, r.end));
    let mut out: Vec<Range<u32>> = Vec::new();
    for r in sorted {
        match out.last_mut() {
            Some(last) if last.end >= r.start => last.end = last.end.max(r.end),
            _ => out.push(r),
        }
    }
    out
}

/// The sample ranges `parts` hold, as text, for messages.
pub fn describe(parts: &[(PathBuf, FilmHeader)]) -> String {
    parts
        .iter()
        .map(|(path, part)| format!("{} ({})", path.display(), format_ranges(&part.ranges)))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_union_joins_touching_ranges_only() {
        assert_eq!(
            union([12..16, 0..4, 4..8, 16..17].into_iter()),
            vec![0..8, 12..17]
        );
    }
}
