//! Per-stage counts and times, and the table `--profile` prints.
//!
//! Each bulk stage call is timed with one `Instant` pair and adds its items in and out; a
//! worker keeps its own [`Profile`] and the driver sums them after the render. Seconds are
//! therefore summed over workers (CPU-seconds of stage work); the table divides them by
//! the thread count to set them beside the render's wall time.

use serde::Serialize;
use std::time::Instant;
use wavepath_stages::features::LeftOut;
use wavepath_stages::megakernel::PathLoopCounts;
use wavepath_stages::queue::{EscapedQueue, HitQueue, PathQueue, ShadowQueue};

/// The stages of the pipeline, in the order a wave runs them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Camera rays.
    Generate,
    /// Closest hits.
    Intersect,
    /// Paths split into children before they are shaded (the `branching` estimator only).
    Branch,
    /// Emission, NEE, continuation.
    Shade,
    /// Environment radiance for rays that left the scene (only with an environment).
    Escape,
    /// Shadow rays.
    Occlude,
    /// Russian roulette and compaction.
    Compact,
    /// Film sums.
    Accumulate,
    /// Everything but the film sums, one path at a time: every path under `--pipeline
    /// megakernel`, and in the wavefront a batch's last few paths
    /// ([`wavepath_stages::kernels::tail_paths`]).
    PathLoop,
}

impl Stage {
    /// Every stage, in pipeline order.
    pub const ALL: [Stage; 9] = [
        Stage::Generate,
        Stage::Intersect,
        Stage::Branch,
        Stage::Shade,
        Stage::Escape,
        Stage::Occlude,
        Stage::Compact,
        Stage::Accumulate,
        Stage::PathLoop,
    ];

    /// The stage's name in tables and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Generate => "generate",
            Stage::Intersect => "intersect",
            Stage::Branch => "branch",
            Stage::Shade => "shade",
            Stage::Escape => "escape",
            Stage::Occlude => "occlude",
            Stage::Compact => "compact",
            Stage::Accumulate => "accumulate",
            Stage::PathLoop => "path loop",
        }
    }

    /// Bytes of queue data the stage moved in the calls `stat` counts: items in ×
    /// [`Self::bytes_per_item`], except for the branch stage, whose work is per child.
    pub fn bytes(self, stat: &StageStat) -> u64 {
        let items = if self == Stage::Branch {
            stat.items_out
        } else {
            stat.items_in
        };
        items * self.bytes_per_item() as u64
    }

    /// Bytes of queue data the stage reads and writes per item in (per item out for
    /// [`Stage::Branch`]), from the queue layouts.
    pub fn bytes_per_item(self) -> usize {
        const V3: usize = 12;
        match self {
            // Writes a whole path.
            Stage::Generate => PathQueue::ITEM_BYTES,
            // Reads origin + direction, writes a hit.
            Stage::Intersect => 2 * V3 + HitQueue::ITEM_BYTES,
            // Per item *out* (see `bytes`): a child's path and hit written, its parent's
            // read (once per child: the parent is read again for each).
            Stage::Branch => 2 * (PathQueue::ITEM_BYTES + HitQueue::ITEM_BYTES),
            // Reads the hit and the path, writes the path back and a shadow ray, updates
            // the sample radiance.
            Stage::Shade => {
                HitQueue::ITEM_BYTES + 2 * PathQueue::ITEM_BYTES + ShadowQueue::ITEM_BYTES + 2 * V3
            }
            // Reads an index, the path's direction, pdf, throughput and slot, updates its
            // sample radiance.
            Stage::Escape => EscapedQueue::ITEM_BYTES + 2 * V3 + 4 + 4 + 2 * V3,
            // Reads a shadow ray, updates a radiance.
            Stage::Occlude => ShadowQueue::ITEM_BYTES + 2 * V3,
            // Reads a path, writes it (survivor) or its radiance (ended).
            Stage::Compact => 2 * PathQueue::ITEM_BYTES,
            // Reads a radiance, updates (reads and writes) the three exact sums, the three
            // f64 sums of squares and the count.
            Stage::Accumulate => {
                V3 + 2
                    * (3 * std::mem::size_of::<wavepath_stages::film::exact_sum::ExactSum>()
                        + 24
                        + 4)
            }
            // One path's state, kept in registers; the radiance written at its end. (A
            // wavefront tail's paths also read their state from the queue once and their
            // radiance so far: not counted.)
            Stage::PathLoop => V3,
        }
    }
}

/// Counts and time of one stage.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct StageStat {
    /// Bulk calls.
    pub calls: u64,
    /// Items the calls took.
    pub items_in: u64,
    /// Items the calls produced.
    pub items_out: u64,
    /// Nanoseconds inside the calls, summed over workers.
    pub nanos: u64,
}

/// Counts and times of every stage.
#[derive(Clone, Copy, Debug, Default)]
pub struct Profile {
    /// Indexed by `Stage as usize`.
    pub stages: [StageStat; 9],
    /// Closest-hit rays traced (camera and continuation rays).
    pub closest_rays: u64,
    /// Shadow rays traced.
    pub shadow_rays: u64,
    /// Shadow rays that reached their light (by the occlude stage or the per-path loop).
    pub unblocked_shadow_rays: u64,
    /// Closest-hit rays that hit nothing (left the scene).
    pub missed_rays: u64,
    /// Texture lookups made by the shade stage.
    pub texture_lookups: u64,
    /// Scattering events at dielectric (glass) surfaces.
    pub dielectric_events: u64,
    /// The most paths one worker's queue held at once.
    pub peak_paths: u64,
}

impl Profile {
    /// Records one call of `stage` that began at `start`.
    #[inline]
    pub fn record(&mut self, stage: Stage, start: Instant, items_in: usize, items_out: usize) {
        let s = &mut self.stages[stage as usize];
        s.calls += 1;
        s.items_in += items_in as u64;
        s.items_out += items_out as u64;
        s.nanos += start.elapsed().as_nanos() as u64;
    }

    /// Adds what the per-path loop counted about its rays and events.
    pub fn add_path_loop(&mut self, counts: &PathLoopCounts) {
        self.closest_rays += counts.closest_rays as u64;
        self.shadow_rays += counts.shadow_rays as u64;
        self.unblocked_shadow_rays += counts.unblocked as u64;
        self.missed_rays += counts.missed as u64;
        self.texture_lookups += counts.texture_lookups as u64;
        self.dielectric_events += counts.dielectric_events as u64;
    }

    /// Rays traced: closest-hit plus shadow rays.
    pub fn rays(&self) -> u64 {
        self.closest_rays + self.shadow_rays
    }

    /// Adds `other` into `self`.
    pub fn merge(&mut self, other: &Profile) {
        for (a, b) in self.stages.iter_mut().zip(other.stages.iter()) {
            a.calls += b.calls;
            a.items_in += b.items_in;
            a.items_out += b.items_out;
            a.nanos += b.nanos;
        }
        self.closest_rays += other.closest_rays;
        self.shadow_rays += other.shadow_rays;
        self.unblocked_shadow_rays += other.unblocked_shadow_rays;
        self.missed_rays += other.missed_rays;
        self.texture_lookups += other.texture_lookups;
        self.dielectric_events += other.dielectric_events;
        self.peak_paths = self.peak_paths.max(other.peak_paths);
    }

    /// Timed stage calls, each costing one [`Instant`] pair.
    pub fn timed_calls(&self) -> u64 {
        self.stages.iter().map(|s| s.calls).sum()
    }

    /// Share of the workers' time spent reading the clock for this profile: timed calls ×
    /// the measured cost of one `Instant::now` + `elapsed` pair, over the render's
    /// worker-seconds.
    pub fn timing_overhead(&self, render_seconds: f64, threads: usize) -> f64 {
        self.timed_calls() as f64 * timer_pair_seconds()
            / (render_seconds * threads.max(1) as f64).max(1e-12)
    }

    /// Share of the render's wall time the stage timings account for (worker-seconds
    /// divided by threads).
    pub fn covered_fraction(&self, render_seconds: f64, threads: usize) -> f64 {
        let nanos: u64 = self.stages.iter().map(|s| s.nanos).sum();
        nanos as f64 * 1e-9 / threads.max(1) as f64 / render_seconds.max(1e-12)
    }

    /// The stage's record.
    pub fn get(&self, stage: Stage) -> &StageStat {
        &self.stages[stage as usize]
    }

    /// The `--stats` JSON: per-stage calls, items, seconds (worker seconds divided by
    /// `threads`) and bytes of queue data moved, what was left out, and totals.
    pub fn stats_json(
        &self,
        render_seconds: f64,
        load_seconds: f64,
        threads: usize,
        paths: u64,
        left_out: &[LeftOut],
    ) -> serde_json::Value {
        let stages: Vec<serde_json::Value> = Stage::ALL
            .iter()
            .filter(|stage| self.get(**stage).calls > 0)
            .map(|&stage| {
                let s = self.get(stage);
                serde_json::json!({
                    "name": stage.name(),
                    "calls": s.calls,
                    "items_in": s.items_in,
                    "items_out": s.items_out,
                    "seconds": s.nanos as f64 * 1e-9 / threads.max(1) as f64,
                    "bytes": stage.bytes(s),
                })
            })
            .collect();
        let rays = self.closest_rays + self.shadow_rays;
        serde_json::json!({
            "seconds": render_seconds,
            "load_seconds": load_seconds,
            "threads": threads,
            "stages": stages,
            "left_out": left_out
                .iter()
                .map(|l| serde_json::json!({"stage": l.stage, "reason": l.reason}))
                .collect::<Vec<_>>(),
            "paths": paths,
            "rays": rays,
            "closest_rays": self.closest_rays,
            "shadow_rays": self.shadow_rays,
            "unblocked_shadow_rays": self.unblocked_shadow_rays,
            "missed_rays": self.missed_rays,
            "texture_lookups": self.texture_lookups,
            "dielectric_events": self.dielectric_events,
            "peak_queue_paths": self.peak_paths,
            "stage_seconds_fraction": self.covered_fraction(render_seconds, threads),
            "timing_overhead_fraction": self.timing_overhead(render_seconds, threads),
            "mpaths_per_second": paths as f64 / render_seconds.max(1e-12) * 1e-6,
            "mrays_per_second": rays as f64 / render_seconds.max(1e-12) * 1e-6,
        })
    }

    /// The `--profile` table; stage seconds are worker-seconds divided by `threads`.
    pub fn table(&self, render_seconds: f64, threads: usize) -> String {
        let mut out = format!(
            "{:<11} {:>8} {:>13} {:>13} {:>9} {:>6} {:>11} {:>7}\n",
            "stage", "calls", "items in", "items out", "seconds", "%", "Mitems/s", "B/item"
        );
        for stage in Stage::ALL {
            let s = self.get(stage);
            if s.calls == 0 {
                // Not run for this scene: `wavepath_stages::features::left_out` says why.
                continue;
            }
            let seconds = s.nanos as f64 * 1e-9 / threads.max(1) as f64;
            out += &format!(
                "{:<11} {:>8} {:>13} {:>13} {:>9.3} {:>5.1}% {:>11.2} {:>7}\n",
                stage.name(),
                s.calls,
                s.items_in,
                s.items_out,
                seconds,
                100.0 * seconds / render_seconds.max(1e-12),
                s.items_in as f64 / seconds.max(1e-12) * 1e-6,
                stage.bytes_per_item()
            );
        }
        out += &format!(
            "{:<11} {:>8} {:>13} {:>13} {:>9.3} {:>5.1}%   (stage time per thread / render time)\n",
            "all stages",
            "",
            "",
            "",
            self.covered_fraction(render_seconds, threads) * render_seconds,
            100.0 * self.covered_fraction(render_seconds, threads)
        );
        out += &format!("peak paths in one worker's queue: {}\n", self.peak_paths);
        out += &format!(
            "timing overhead: {} timed calls, {:.3}% of worker time\n",
            self.timed_calls(),
            100.0 * self.timing_overhead(render_seconds, threads)
        );
        out
    }
}

/// Seconds one `Instant::now` + `elapsed` pair costs on this machine, measured once (the
/// median of 9 runs of 2000 pairs, a few milliseconds in all).
pub fn timer_pair_seconds() -> f64 {
    static COST: std::sync::OnceLock<f64> = std::sync::OnceLock::new();
    *COST.get_or_init(|| {
        const PAIRS: u32 = 2000;
        let mut runs: Vec<f64> = (0..9)
            .map(|_| {
                let start = Instant::now();
                let mut sink = 0u128;
                for _ in 0..PAIRS {
                    sink = sink
                        .wrapping_add(std::hint::black_box(Instant::now()).elapsed().as_nanos());
                }
                std::hint::black_box(sink);
                start.elapsed().as_secs_f64() / f64::from(PAIRS)
            })
            .collect();
        runs.sort_by(f64::total_cmp);
        runs[runs.len() / 2]
    })
}
