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
use anyhow::{Result, bail};
use std::ops::Range;
use std::path::PathBuf;

/// Adds `parts` (each with the file it came from, for messages). They must be of one scene
/// and settings (their identities equal), of one resolution, and hold sample ranges that do
/// not overlap; unless `allow_gaps`, together they must hold every sample index from the
/// lowest to the highest.
pub fn merge(parts: &[(PathBuf, FilmState)], allow_gaps: bool) -> Result<FilmState> {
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
        if a.end < b.start && !allow_gaps {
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

    // Parts in the order of their first sample index, so that the f64 second moments are
    // added in sample order.
    let mut order: Vec<usize> = (0..parts.len()).collect();
    order.sort_by_key(|&i| parts[i].1.ranges.first().map(|r| r.start));
    let mut merged = FilmState {
        ranges: coalesce(ranges.into_iter().map(|(r, _)| r)),
        git_revision: env!("WAVEPATH_GIT_REVISION").to_string(),
        ..parts[order[0]].1.clone()
    };
    for &i in &order[1..] {
        let part = &parts[i].1;
        for p in 0..merged.count.len() {
            for c in 0..3 {
                merged.sum[p][c].add(&part.sum[p][c]);
                merged.sum_sq[p][c] += part.sum_sq[p][c];
            }
            merged.count[p] = merged.count[p]
                .checked_add(part.count[p])
                .ok_or_else(|| anyhow::anyhow!("more than 2^32 - 1 samples in a pixel"))?;
        }
        merged.dropped += part.dropped;
    }
    Ok(merged)
}

/// Sorted ranges with touching neighbours joined: `0..4, 4..8, 12..16` → `0..8, 12..16`.
fn coalesce(sorted: impl Iterator<Item = Range<u32>>) -> Vec<Range<u32>> {
    let mut out: Vec<Range<u32>> = Vec::new();
    for r in sorted {
        match out.last_mut() {
            Some(last) if last.end == r.start => last.end = r.end,
            _ => out.push(r),
        }
    }
    out
}

/// The sample ranges `parts` hold, as text, for messages.
pub fn describe(parts: &[(PathBuf, FilmState)]) -> String {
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
    fn coalesce_joins_touching_ranges_only() {
        assert_eq!(
            coalesce([0..4, 4..8, 12..16, 16..17].into_iter()),
            vec![0..8, 12..17]
        );
    }
}
