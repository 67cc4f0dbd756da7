//! The EXR file wavepath writes: an image for viewers and the film's whole state, so that the
//! same file is the output, a checkpoint to resume from, and a shard to merge.
//!
//! One layer holds:
//! - `R`, `G`, `B` (f32): each pixel's mean, what viewers show and `compare` reads;
//! - `variance.R`, `.G`, `.B` (f32): the variance of that mean, s²/n from the second moments
//!   (0 where a pixel has fewer than 2 samples);
//! - `count` (u32): samples accepted per pixel (NaN or infinite samples are dropped);
//! - `wavepath.sum.C.00` … `.09` (u32): the exact radiance sum of channel C, the ten 32-bit
//!   words of an [`ExactSum`], least significant first;
//! - `wavepath.sum2.C.lo`, `.hi` (u32): the bits of the f64 sum of squares of channel C.
//!
//! One text attribute of the header, `wavepath`, records how the samples were made, a
//! `key=value` line each: `scene_hash` (of the scene's files), `estimator`, `sampler`,
//! `seed`, `bvh`, `camera_bins` (`off` under `--no-camera-bins`, see
//! [`wavepath_stages::accel::camera_bins`]), `shadow_occluders` (`off` under
//! `--no-shadow-occluders`, see [`wavepath_stages::accel::shadow_occluders`]),
//! `version` (these must match for films to be added), the `sample_ranges`
//! held (`0..4096`, or `0..8,16..24` after a merge with gaps), the `requested_ranges` the
//! render was asked for (more than it holds if a signal stopped it), `spp`, `dropped`,
//! `git_revision`, and `checksum`, a SHA-256 of the state, so that a corrupted file is
//! refused rather than resumed from. One attribute, not one per key, because the EXR
//! writer orders the others by a hash map: with one, the same film gives the same bytes.
//! For the same reason the scan lines are written in increasing order.

use crate::film::Film;
use crate::film::channels::{Column, LazyChannel};
use crate::film::pixel_sums::{PixelSum, PixelSums, PixelSumsMut};
use crate::image::Image;
use crate::scene::hash::hex;
use crate::sys::atomic_file::write_atomically_by;
use anyhow::{Context, Result, anyhow, bail};
use exr::meta::attribute::LineOrder;
use exr::prelude::{
    AnyChannel, AnyChannels, AttributeValue, Blocks, Compression, Encoding, Layer, LayerAttributes,
    Text, WritableImage,
};
use sha2::{Digest, Sha256};
use std::io::{BufWriter, Cursor, Read, Seek, SeekFrom, Write};
use std::ops::Range;
use std::path::Path;
use wavepath_stages::film::exact_sum::ExactSum;
use wavepath_stages::film::tile::Tile;

/// The colour channels, in the order of the sums.
pub(crate) const CHANNELS: [&str; 3] = ["R", "G", "B"];
/// The prefix of the channels that hold the film's state.
pub(crate) const PREFIX: &str = "wavepath.";
/// The header attribute holding the `key=value` lines.
pub(crate) const HEADER_ATTRIBUTE: &str = "wavepath";

/// What must be the same for two films' samples to be added together: the scene's files,
/// everything that changes a sample's value, and wavepath's version.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FilmIdentity {
    /// (attribute name without the `wavepath.` prefix, value), in a fixed order.
    pub fields: Vec<(&'static str, String)>,
}

impl FilmIdentity {
    /// The identity of a render of the scene with `scene_hash` under these settings.
    pub fn new(
        scene_hash: &str,
        settings: &crate::pipeline::RenderSettings,
        bvh: wavepath_stages::accel::tracer::BvhKind,
        camera_bins: bool,
        shadow_occluders: bool,
    ) -> Self {
        Self {
            fields: vec![
                ("scene_hash", scene_hash.to_string()),
                ("estimator", settings.estimator_label()),
                ("sampler", settings.sampler.name().to_string()),
                ("seed", settings.seed.to_string()),
                ("bvh", format!("{bvh:?}").to_lowercase()),
                (
                    "camera_bins",
                    if camera_bins { "on" } else { "off" }.to_string(),
                ),
                (
                    "shadow_occluders",
                    if shadow_occluders { "on" } else { "off" }.to_string(),
                ),
                ("version", env!("CARGO_PKG_VERSION").to_string()),
            ],
        }
    }

    /// Fails, naming the first field that differs, unless `other` is the same identity.
    /// `what` and `other_name` say what the two films are, for the message.
    pub fn check_same(&self, other: &FilmIdentity, what: &str) -> Result<()> {
        for ((name, mine), (_, theirs)) in self.fields.iter().zip(&other.fields) {
            if mine != theirs {
                bail!(
                    "{what} has {name} `{theirs}` but this render has `{mine}`: its samples \
                     cannot be added to these"
                );
            }
        }
        Ok(())
    }
}

/// A film's whole state, per pixel in row-major order, with what made it.
#[derive(Clone, Debug, PartialEq)]
pub struct FilmState {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Exact Σ radiance per pixel and channel.
    pub sum: Vec<[ExactSum; 3]>,
    /// Σ radiance² per pixel and channel (f64).
    pub sum_sq: Vec<[f64; 3]>,
    /// Accepted samples per pixel.
    pub count: Vec<u32>,
    /// NaN or infinite samples dropped, over the whole film.
    pub dropped: u64,
    /// How the samples were made.
    pub identity: FilmIdentity,
    /// The sample indices of every pixel the film holds: sorted, disjoint, non-empty.
    pub ranges: Vec<Range<u32>>,
    /// The sample indices it was asked for: more than `ranges` if a signal stopped the
    /// render.
    pub requested: Vec<Range<u32>>,
    /// The git revision of the wavepath that wrote it (recorded, not checked).
    pub git_revision: String,
}

impl FilmState {
    /// A `width` × `height` film of no samples, to hold sample indices `ranges` of the
    /// `requested` ones made as `identity` says once they are added.
    pub fn empty(
        width: u32,
        height: u32,
        identity: FilmIdentity,
        ranges: Vec<Range<u32>>,
        requested: Vec<Range<u32>>,
    ) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            sum: vec![[ExactSum::default(); 3]; n],
            sum_sq: vec![[0.0; 3]; n],
            count: vec![0; n],
            dropped: 0,
            identity,
            ranges,
            requested,
            git_revision: env!("WAVEPATH_GIT_REVISION").to_string(),
        }
    }

    /// The state of `film`, which holds sample indices `ranges` of the `requested` ones,
    /// made as `identity` says.
    pub fn of_film(
        film: &Film,
        identity: FilmIdentity,
        ranges: Vec<Range<u32>>,
        requested: Vec<Range<u32>>,
    ) -> Self {
        let mut state = Self::empty(film.width, film.height, identity, ranges, requested);
        state.dropped = film.dropped();
        for tile in &film.tiles {
            for (i, p) in row_major(&tile.tile, film.width) {
                state.sum[p] = tile.sum[i];
                state.sum_sq[p] = tile.sum_sq[i];
                state.count[p] = tile.count[i];
            }
        }
        state
    }

    /// Samples per pixel the film holds (NaN or infinite ones included).
    pub fn spp(&self) -> u64 {
        self.record().spp()
    }

    /// Each pixel's mean ([`PixelSum::mean`]).
    pub fn mean(&self) -> Image {
        self.image_of(|p, c| p.mean(c))
    }

    /// Each pixel's variance of the mean per channel, (Σx² − (Σx)²/n) / (n (n − 1)), or 0
    /// for fewer than 2 samples ([`PixelSum::variance`]).
    pub fn variance_of_mean(&self) -> Image {
        self.image_of(|p, c| p.variance(c))
    }

    /// The image of `value(pixel, channel)` over every pixel.
    fn image_of(&self, value: impl Fn(PixelSum<'_>, usize) -> f32) -> Image {
        let mut image = Image::black(self.width, self.height);
        for y in 0..self.height {
            for x in 0..self.width {
                let p = self.pixel(x, y);
                image.set(x, y, std::array::from_fn(|c| value(p, c)));
            }
        }
        image
    }

    /// What the file's header records beside the pixels.
    fn record(&self) -> FilmRecord<'_> {
        FilmRecord {
            identity: &self.identity,
            ranges: &self.ranges,
            requested: &self.requested,
            dropped: self.dropped,
            git_revision: &self.git_revision,
        }
    }

    /// The EXR file's bytes.
    pub fn to_exr_bytes(&self) -> Result<Vec<u8>> {
        let mut bytes = Cursor::new(Vec::new());
        encode(self, &self.record(), &mut bytes)?;
        Ok(bytes.into_inner())
    }

    /// Writes the EXR file atomically (the old file stays whole if writing fails).
    pub fn write(&self, path: &Path) -> Result<()> {
        write_atomically_by(path, |file| encode(self, &self.record(), file))
    }
}

impl PixelSums for FilmState {
    fn width(&self) -> u32 {
        self.width
    }

    fn height(&self) -> u32 {
        self.height
    }

    fn pixel(&self, x: u32, y: u32) -> PixelSum<'_> {
        let p = y as usize * self.width as usize + x as usize;
        PixelSum {
            sum: &self.sum[p],
            sum_sq: &self.sum_sq[p],
            count: self.count[p],
        }
    }
}

impl PixelSumsMut for FilmState {
    fn update_row(
        &mut self,
        y: u32,
        mut update: impl FnMut(u32, &mut [ExactSum; 3], &mut [f64; 3], &mut u32),
    ) {
        let start = y as usize * self.width as usize;
        for x in 0..self.width {
            let p = start + x as usize;
            update(x, &mut self.sum[p], &mut self.sum_sq[p], &mut self.count[p]);
        }
    }
}

/// Writes `film`, which holds sample indices `ranges` of the `requested` ones, made as
/// `identity` says, to `path` atomically: the same bytes as [`FilmState::of_film`] then
/// [`FilmState::write`], without the row-major copy of the film that would take.
pub fn write_film(
    film: &Film,
    identity: &FilmIdentity,
    ranges: &[Range<u32>],
    requested: &[Range<u32>],
    path: &Path,
) -> Result<()> {
    let record = FilmRecord {
        identity,
        ranges,
        requested,
        dropped: film.dropped(),
        git_revision: env!("WAVEPATH_GIT_REVISION"),
    };
    write_atomically_by(path, |file| encode(film, &record, file))
}

/// What a film file records beside its pixels.
pub(crate) struct FilmRecord<'a> {
    pub(crate) identity: &'a FilmIdentity,
    pub(crate) ranges: &'a [Range<u32>],
    pub(crate) requested: &'a [Range<u32>],
    pub(crate) dropped: u64,
    pub(crate) git_revision: &'a str,
}

impl FilmRecord<'_> {
    /// Samples per pixel the ranges hold.
    fn spp(&self) -> u64 {
        self.ranges.iter().map(|r| u64::from(r.end - r.start)).sum()
    }
}

/// SHA-256 of a film's state (sizes, sums in row-major order, counts, dropped, ranges,
/// identity, and the requested ranges where they differ from those held), in hex.
fn checksum(pixels: &impl PixelSums, record: &FilmRecord<'_>) -> String {
    let mut checksum = Checksum::new(pixels.width(), pixels.height());
    for y in 0..pixels.height() {
        pixels.for_each_in_row(y, 0, pixels.width(), |p| {
            checksum.pixel(p.sum, p.sum_sq, p.count);
        });
        checksum.end_row();
    }
    checksum.finish(record)
}

/// The film's checksum computed row by row, as the writer produces rows and as the
/// reader (`film::reading`) decodes them.
pub(crate) struct Checksum {
    hash: Sha256,
    /// A row's bytes, gathered and hashed at once: the same bytes as one update per word,
    /// with fewer calls.
    row: Vec<u8>,
}

impl Checksum {
    /// The checksum of a `width` × `height` film, before its first row.
    pub(crate) fn new(width: u32, height: u32) -> Self {
        let mut hash = Sha256::new();
        hash.update(width.to_le_bytes());
        hash.update(height.to_le_bytes());
        Self {
            hash,
            row: Vec::new(),
        }
    }

    /// Adds the next pixel of the current row.
    pub(crate) fn pixel(&mut self, sum: &[ExactSum; 3], sum_sq: &[f64; 3], count: u32) {
        for c in 0..3 {
            for w in sum[c].to_words() {
                self.row.extend_from_slice(&w.to_le_bytes());
            }
            self.row
                .extend_from_slice(&sum_sq[c].to_bits().to_le_bytes());
        }
        self.row.extend_from_slice(&count.to_le_bytes());
    }

    /// Ends the current row.
    pub(crate) fn end_row(&mut self) {
        self.hash.update(&self.row);
        self.row.clear();
    }

    /// The digest, after the last row, of the film with `record`.
    pub(crate) fn finish(mut self, record: &FilmRecord<'_>) -> String {
        let h = &mut self.hash;
        h.update(record.dropped.to_le_bytes());
        h.update(format_ranges(record.ranges).as_bytes());
        for (name, value) in &record.identity.fields {
            h.update(name.as_bytes());
            h.update([0]);
            h.update(value.as_bytes());
            h.update([0]);
        }
        // Only where they differ, so that the files of finished renders written before the
        // requested ranges were recorded keep their checksums.
        if record.requested != record.ranges {
            h.update(b"requested_ranges\0");
            h.update(format_ranges(record.requested).as_bytes());
        }
        hex(&self.hash.finalize())
    }
}

/// How the blocks are compressed and laid out: run-length coded scan lines, in increasing
/// order (one order, so that the same film gives the same bytes). Of the 43 channels, 30
/// hold the exact sums' words, whose high words are constant over most of the image, and
/// run lengths take those nearly as well as ZIP does at a fraction of its time. Re-encoding
/// the same 1920×1080 film: RLE 0.43 s and 66 MB, ZIP (16 lines) 2.56 s and 56 MB, PIZ
/// 2.08 s and 75 MB, uncompressed 0.38 s and 357 MB; RLE files are 8–19 % larger than ZIP's
/// (BENCHMARKS.md, "Writing the EXR and PNG").
const ENCODING: Encoding = Encoding {
    compression: Compression::RLE,
    blocks: Blocks::ScanLines,
    line_order: LineOrder::Increasing,
};

/// Stands for the checksum in the header while the file is written: as long as the hex
/// digest, which then overwrites it in place ([`fill_in_checksum`]).
const CHECKSUM_PLACEHOLDER: &str =
    "................................................................";

/// How far into a file its header's checksum line is looked for: the header is a few KB.
const HEADER_SEARCH_BYTES: u64 = 1 << 20;

/// Encodes the EXR file of `pixels` and `record` into `out`. The channels are computed
/// scan line by scan line as the encoder asks for them ([`LazyChannel`]). The checksum is
/// computed beside it meanwhile (`rayon::join`) and written into the header afterwards: on a
/// CPU without SHA instructions it took about as long as the rest of a 1080p file's write,
/// and beside it the whole command ran 0.93× as long on two cores (BENCHMARKS.md, "Writing
/// the EXR and PNG"). The bytes are those of a file whose header had the checksum from the start.
fn encode(
    pixels: &impl PixelSums,
    record: &FilmRecord<'_>,
    out: &mut (impl Read + Write + Seek + Send),
) -> Result<()> {
    let (encoded, digest) = rayon::join(
        || encode_with_placeholder(pixels, record, &mut *out),
        || checksum(pixels, record),
    );
    encoded?;
    fill_in_checksum(out, &digest)
}

/// Overwrites [`CHECKSUM_PLACEHOLDER`] in the header of the EXR file in `out` with
/// `digest`.
fn fill_in_checksum(out: &mut (impl Read + Write + Seek), digest: &str) -> Result<()> {
    if digest.len() != CHECKSUM_PLACEHOLDER.len() {
        bail!(
            "a checksum of {} characters, not {}",
            digest.len(),
            CHECKSUM_PLACEHOLDER.len()
        );
    }
    // The checksum line follows `git_revision`'s, so a newline precedes it; and the header
    // comes first in the file, so the first occurrence is the header's.
    let line = format!("\nchecksum={CHECKSUM_PLACEHOLDER}\n");
    out.seek(SeekFrom::Start(0))?;
    let mut head = Vec::new();
    Read::take(&mut *out, HEADER_SEARCH_BYTES).read_to_end(&mut head)?;
    let at = head
        .windows(line.len())
        .position(|w| w == line.as_bytes())
        .ok_or_else(|| anyhow!("the EXR header has no checksum line to fill in"))?;
    out.seek(SeekFrom::Start((at + "\nchecksum=".len()) as u64))?;
    out.write_all(digest.as_bytes())?;
    Ok(())
}

/// [`encode`] with [`CHECKSUM_PLACEHOLDER`] for the checksum.
fn encode_with_placeholder(
    pixels: &impl PixelSums,
    record: &FilmRecord<'_>,
    out: &mut (impl Write + Seek),
) -> Result<()> {
    let mut channels = Vec::new();
    let mut channel = |name: String, column: Column| {
        channels.push(AnyChannel::new(
            name.as_str(),
            LazyChannel { pixels, column },
        ));
    };
    for (c, name) in CHANNELS.iter().enumerate() {
        channel(name.to_string(), Column::Mean(c));
        channel(format!("variance.{name}"), Column::Variance(c));
        for w in 0..ExactSum::WORDS {
            channel(format!("{PREFIX}sum.{name}.{w:02}"), Column::SumWord(c, w));
        }
        for (half, high) in [("lo", false), ("hi", true)] {
            channel(
                format!("{PREFIX}sum2.{name}.{half}"),
                Column::SumSquaresHalf(c, high),
            );
        }
    }
    channel("count".to_string(), Column::Count);

    let mut lines: Vec<(&str, String)> = record.identity.fields.clone();
    lines.extend([
        ("sample_ranges", format_ranges(record.ranges)),
        ("requested_ranges", format_ranges(record.requested)),
        ("spp", record.spp().to_string()),
        ("dropped", record.dropped.to_string()),
        ("git_revision", record.git_revision.to_string()),
        ("checksum", CHECKSUM_PLACEHOLDER.to_string()),
    ]);
    let header: String = lines
        .iter()
        .map(|(name, value)| format!("{name}={value}\n"))
        .collect();
    let text = Text::new_or_none(header.as_str())
        .ok_or_else(|| anyhow!("the header `{header}` is not plain ASCII text"))?;
    let mut attributes = LayerAttributes::named("wavepath");
    attributes
        .other
        .insert(Text::from(HEADER_ATTRIBUTE), AttributeValue::Text(text));

    let layer = Layer::new(
        (pixels.width() as usize, pixels.height() as usize),
        attributes,
        ENCODING,
        AnyChannels::sort(channels.into()),
    );
    let image = exr::prelude::Image::from_layer(layer);
    let mut buffered = BufWriter::new(out);
    image
        .write()
        .to_buffered(&mut buffered)
        .context("cannot encode the EXR image")?;
    buffered.flush()?;
    Ok(())
}

/// Each pixel of `tile` as (its index in the tile, its index in the row-major image of
/// width `width`).
fn row_major(tile: &Tile, width: u32) -> impl Iterator<Item = (usize, usize)> + '_ {
    (0..tile.pixels()).map(move |i| {
        let (x, y) = tile.pixel(i);
        (i, y as usize * width as usize + x as usize)
    })
}

/// `0..8,16..24`.
pub fn format_ranges(ranges: &[Range<u32>]) -> String {
    ranges
        .iter()
        .map(|r| format!("{}..{}", r.start, r.end))
        .collect::<Vec<_>>()
        .join(",")
}

/// The inverse of [`format_ranges`]: sorted, disjoint, non-empty ranges, or an error.
pub fn parse_ranges(text: &str) -> Result<Vec<Range<u32>>> {
    let mut ranges: Vec<Range<u32>> = Vec::new();
    for part in text.split(',') {
        let (a, b) = part
            .split_once("..")
            .ok_or_else(|| anyhow!("`{part}` is not a sample range A..B"))?;
        let (a, b): (u32, u32) = (
            a.parse().with_context(|| format!("`{part}`: bad start"))?,
            b.parse().with_context(|| format!("`{part}`: bad end"))?,
        );
        if a >= b || ranges.last().is_some_and(|last| last.end > a) {
            bail!("sample ranges `{text}` are not sorted, disjoint and non-empty");
        }
        ranges.push(a..b);
    }
    Ok(ranges)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 37×20 film in 16-pixel tiles (ragged on the right and at the bottom) whose pixels
    /// all hold different sums and counts.
    fn ragged_film() -> Film {
        let mut film = Film::new(37, 20, 16);
        for tile in &mut film.tiles {
            for i in 0..tile.tile.pixels() {
                let (x, y) = tile.tile.pixel(i);
                for k in 0..(x + 3 * y) % 7 {
                    for c in 0..3 {
                        let v = (x * 31 + y * 7 + c as u32 * 3 + k) as f32 * 0.37;
                        tile.sum[i][c].add_f32(v);
                        tile.sum_sq[i][c] += f64::from(v) * f64::from(v);
                    }
                    tile.count[i] += 1;
                }
            }
        }
        film.tiles[3].dropped = 2;
        film
    }

    /// The identity of a render with the default settings of a scene whose hash is `scene`.
    fn plain_identity() -> FilmIdentity {
        FilmIdentity::new(
            "scene",
            &Default::default(),
            Default::default(),
            false,
            false,
        )
    }

    #[test]
    fn a_film_is_written_from_its_tiles_with_the_bytes_of_its_row_major_state() {
        let film = ragged_film();
        let identity = plain_identity();
        let ranges: Vec<Range<u32>> = std::iter::once(3..9).collect();
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("film.exr");
        write_film(&film, &identity, &ranges, &ranges, &path).expect("writes");
        let state = FilmState::of_film(&film, identity, ranges.clone(), ranges.clone());
        assert_eq!(
            std::fs::read(&path).expect("reads"),
            state.to_exr_bytes().expect("encodes"),
        );
        let read = FilmState::read(&path).expect("parses");
        assert_eq!(read, state);
        assert_eq!(read.mean(), film.mean());
        assert_eq!(read.dropped, 2);
    }

    #[test]
    fn the_checksum_computed_beside_the_encoding_lands_in_the_header() {
        let film = ragged_film();
        let identity = plain_identity();
        let held: Vec<Range<u32>> = std::iter::once(0..4).collect();
        let state = FilmState::of_film(&film, identity, held.clone(), held);
        let bytes = state.to_exr_bytes().expect("encodes");
        let line = format!("\nchecksum={}\n", checksum(&state, &state.record()));
        let found = bytes.windows(line.len()).filter(|w| *w == line.as_bytes());
        assert_eq!(found.count(), 1, "the digest is in the header once");
        let placeholder = CHECKSUM_PLACEHOLDER.as_bytes();
        assert!(!bytes.windows(placeholder.len()).any(|w| w == placeholder));
    }
}
