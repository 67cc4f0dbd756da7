//! Reading a film file ([`crate::film::file`]) scan-line block by block, so that resuming a
//! checkpoint or merging shards holds one block of the file at a time, never the file's
//! decoded channels: each row of sums goes straight where it belongs (the render's tiles,
//! the merged film), while the row's bytes feed the checksum, which is checked at the end.
//! What the header records is read first, alone, so that every check that needs no pixel
//! is made before any pixel is decoded.

use crate::film::file::{
    CHANNELS, Checksum, FilmIdentity, FilmRecord, FilmState, HEADER_ATTRIBUTE, PREFIX, parse_ranges,
};
use anyhow::{Context, Result, anyhow, bail};
use exr::block::UncompressedBlock;
use exr::block::reader::ChunksReader;
use exr::meta::BlockDescription;
use exr::meta::attribute::{AttributeValue, SampleType, Text};
use exr::meta::header::Header;
use std::fs::File;
use std::io::{BufReader, Cursor, Read, Seek};
use std::ops::Range;
use std::path::Path;
use wavepath_stages::film::exact_sum::ExactSum;

/// What a film file's header records beside the pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct FilmHeader {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// How the samples were made.
    pub identity: FilmIdentity,
    /// The sample indices every pixel holds: sorted, disjoint, non-empty.
    pub ranges: Vec<Range<u32>>,
    /// The sample indices the render (or the parts of a merge) was asked for; the same as
    /// `ranges` unless a signal stopped it early. Files written before it was recorded
    /// read as complete.
    pub requested: Vec<Range<u32>>,
    /// NaN or infinite samples dropped, over the whole film.
    pub dropped: u64,
    /// The git revision of the wavepath that wrote it (recorded, not checked).
    pub git_revision: String,
    /// The recorded SHA-256 of the state.
    checksum: String,
}

impl FilmHeader {
    /// The header of the film file at `path`, without reading its pixels.
    pub fn read(path: &Path) -> Result<Self> {
        let meta =
            exr::meta::MetaData::read_from_file(path, false).with_context(|| not_a_film(path))?;
        let header = single_layer(&meta.headers).with_context(|| not_a_film(path))?;
        Self::from_exr(header).with_context(|| not_a_film(path))
    }

    /// True if the film holds fewer samples than were asked for: its render was stopped.
    pub fn stopped_early(&self) -> bool {
        self.ranges != self.requested
    }

    /// What the header records, as the writer and the checksum see it.
    pub(crate) fn record(&self) -> FilmRecord<'_> {
        FilmRecord {
            identity: &self.identity,
            ranges: &self.ranges,
            requested: &self.requested,
            dropped: self.dropped,
            git_revision: &self.git_revision,
        }
    }

    /// The header an EXR layer's header holds.
    fn from_exr(header: &Header) -> Result<Self> {
        let lines = match header
            .own_attributes
            .other
            .get(&Text::from(HEADER_ATTRIBUTE))
        {
            Some(AttributeValue::Text(t)) => t.to_string(),
            _ => bail!("no text attribute `{HEADER_ATTRIBUTE}`: not written by wavepath"),
        };
        let find = |name: &str| {
            lines
                .lines()
                .find_map(|line| line.strip_prefix(name)?.strip_prefix('='))
        };
        let text = |name: &str| -> Result<String> {
            find(name)
                .map(str::to_string)
                .ok_or_else(|| anyhow!("the `{HEADER_ATTRIBUTE}` attribute has no {name}="))
        };
        let template = FilmIdentity::new("", &Default::default(), Default::default(), false, false);
        let identity = FilmIdentity {
            fields: (template.fields.iter())
                .map(|(name, _)| Ok((*name, text(name)?)))
                .collect::<Result<_>>()?,
        };
        let ranges = parse_ranges(&text("sample_ranges")?)?;
        let requested = match find("requested_ranges") {
            Some(recorded) => parse_ranges(recorded)?,
            None => ranges.clone(),
        };
        let size = header.layer_size;
        Ok(Self {
            width: u32::try_from(size.width()).context("width")?,
            height: u32::try_from(size.height()).context("height")?,
            identity,
            ranges,
            requested,
            dropped: text("dropped")?
                .parse()
                .context("attribute wavepath.dropped is not a count")?,
            git_revision: text("git_revision")?,
            checksum: text("checksum")?,
        })
    }
}

/// One pixel's sums as a film file holds them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StoredPixel {
    /// Σ radiance per channel, exact.
    pub sum: [ExactSum; 3],
    /// Σ radiance² per channel.
    pub sum_sq: [f64; 3],
    /// Accepted samples.
    pub count: u32,
}

/// Reads the film file at `path`, calling `visit(y, row)` with each row of pixels from the
/// top, and checks its checksum at the end: an error there means the rows seen were
/// corrupted, and what `visit` made of them must be thrown away. Returns the header.
pub fn read_rows(
    path: &Path,
    visit: impl FnMut(u32, &[StoredPixel]) -> Result<()>,
) -> Result<FilmHeader> {
    let file = File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    read_rows_from(BufReader::new(file), visit).with_context(|| not_a_film(path))
}

/// [`read_rows`] of a film file's bytes from `source`.
pub fn read_rows_from(
    source: impl Read + Seek,
    mut visit: impl FnMut(u32, &[StoredPixel]) -> Result<()>,
) -> Result<FilmHeader> {
    let reader = exr::block::read(source, false).context("cannot read the EXR headers")?;
    let header = FilmHeader::from_exr(single_layer(reader.headers())?)?;
    let exr_header = single_layer(reader.headers())?.clone();
    let roles = channel_roles(&exr_header)?;
    let width = header.width as usize;
    let mut raw = vec![RawPixel::default(); width];
    let mut row = vec![StoredPixel::default(); width];
    let mut checksum = Checksum::new(header.width, header.height);
    let mut next_row = 0usize;
    let blocks = (reader.all_chunks(false))
        .context("cannot read the EXR blocks")?
        .sequential_decompressor(false);
    for block in blocks {
        let block: UncompressedBlock =
            block.context("cannot decode the EXR image (truncated or corrupted?)")?;
        let (top, lines) = (block.index.pixel_position.y(), block.index.pixel_size.y());
        if top != next_row || block.index.pixel_position.x() != 0 {
            bail!("its scan lines are not in increasing order: not written by wavepath");
        }
        let mut line_of = top;
        for line in block.lines(&exr_header.channels) {
            let y = line.location.position.y();
            if y != line_of {
                finish_row(&mut checksum, &raw, &mut row, line_of, &mut visit)?;
                line_of = y;
            }
            fill(&mut raw, roles[line.location.channel], line.value)?;
        }
        finish_row(&mut checksum, &raw, &mut row, line_of, &mut visit)?;
        next_row = top + lines;
    }
    if next_row != header.height as usize {
        bail!("it ends after {next_row} of its {} rows", header.height);
    }
    if checksum.finish(&header.record()) != header.checksum {
        bail!("its checksum does not match its contents: the file is corrupted");
    }
    Ok(header)
}

/// A pixel's words as the file's channels hold them.
#[derive(Clone, Copy, Default)]
struct RawPixel {
    sum: [[u32; ExactSum::WORDS]; 3],
    sum_sq: [[u32; 2]; 3],
    count: u32,
}

/// Assembles a finished row of words into `row` and hands it to the checksum and to
/// `visit`.
fn finish_row(
    checksum: &mut Checksum,
    raw: &[RawPixel],
    row: &mut [StoredPixel],
    y: usize,
    visit: &mut impl FnMut(u32, &[StoredPixel]) -> Result<()>,
) -> Result<()> {
    for (pixel, raw) in row.iter_mut().zip(raw) {
        *pixel = StoredPixel {
            sum: raw.sum.map(ExactSum::from_words),
            sum_sq: raw
                .sum_sq
                .map(|[lo, hi]| f64::from_bits(u64::from(lo) | (u64::from(hi) << 32))),
            count: raw.count,
        };
    }
    for p in row.iter() {
        checksum.pixel(&p.sum, &p.sum_sq, p.count);
    }
    checksum.end_row();
    visit(y as u32, row)
}

/// What one channel of the file holds.
#[derive(Clone, Copy)]
enum Role {
    /// A channel for viewers (the mean, its variance): not part of the state.
    Shown,
    /// Word `w` of channel `c`'s exact sum.
    SumWord(usize, usize),
    /// The low (false) or high (true) half of channel `c`'s f64 sum of squares.
    SumSquaresHalf(usize, bool),
    /// The count of accepted samples.
    Count,
}

/// Each channel's role, in the header's order, after checking that every channel of the
/// state is there as 32-bit integers.
fn channel_roles(header: &Header) -> Result<Vec<Role>> {
    let mut wanted: Vec<(String, Role)> = vec![("count".to_string(), Role::Count)];
    for (c, name) in CHANNELS.iter().enumerate() {
        for w in 0..ExactSum::WORDS {
            wanted.push((format!("{PREFIX}sum.{name}.{w:02}"), Role::SumWord(c, w)));
        }
        for (half, high) in [("lo", false), ("hi", true)] {
            let name = format!("{PREFIX}sum2.{name}.{half}");
            wanted.push((name, Role::SumSquaresHalf(c, high)));
        }
    }
    let list = &header.channels.list;
    for (name, _) in &wanted {
        match list.iter().find(|c| c.name.to_string() == *name) {
            Some(c) if c.sample_type == SampleType::U32 => {}
            Some(_) => bail!("channel {name} is not u32 samples"),
            None => bail!("no channel {name}: not written by wavepath's render or merge"),
        }
    }
    Ok(list
        .iter()
        .map(|c| {
            let name = c.name.to_string();
            (wanted.iter())
                .find(|(wanted, _)| *wanted == name)
                .map_or(Role::Shown, |(_, role)| *role)
        })
        .collect())
}

/// Writes one line of one channel (native-endian samples) into `row`.
fn fill(row: &mut [RawPixel], role: Role, samples: &[u8]) -> Result<()> {
    if let Role::Shown = role {
        return Ok(());
    }
    if samples.len() != 4 * row.len() {
        bail!("a line of {} bytes, not {}", samples.len(), 4 * row.len());
    }
    let words = samples
        .chunks_exact(4)
        .map(|b| u32::from_ne_bytes([b[0], b[1], b[2], b[3]]));
    for (pixel, word) in row.iter_mut().zip(words) {
        match role {
            Role::Shown => {}
            Role::SumWord(c, w) => pixel.sum[c][w] = word,
            Role::SumSquaresHalf(c, high) => pixel.sum_sq[c][usize::from(high)] = word,
            Role::Count => pixel.count = word,
        }
    }
    Ok(())
}

/// The one scan-line layer of a film file.
fn single_layer(headers: &[Header]) -> Result<&Header> {
    match headers {
        [header] if matches!(header.blocks, BlockDescription::ScanLines) => Ok(header),
        [_] => bail!("its image is tiled: not written by wavepath"),
        _ => bail!("it has {} layers, not one", headers.len()),
    }
}

impl FilmState {
    /// Reads a file [`Self::write`] wrote, checking its checksum.
    pub fn read(path: &Path) -> Result<Self> {
        let mut pixels = Vec::new();
        let header = read_rows(path, |_, row| {
            pixels.extend_from_slice(row);
            Ok(())
        })?;
        Ok(Self::of_header(header, pixels))
    }

    /// Parses an EXR file's bytes ([`Self::read`] without the file).
    pub fn from_exr_bytes(bytes: &[u8]) -> Result<Self> {
        let mut pixels = Vec::new();
        let header = read_rows_from(Cursor::new(bytes), |_, row| {
            pixels.extend_from_slice(row);
            Ok(())
        })?;
        Ok(Self::of_header(header, pixels))
    }

    /// The state of a file whose header is `header` and whose pixels, row-major, `pixels`.
    fn of_header(header: FilmHeader, pixels: Vec<StoredPixel>) -> Self {
        Self {
            width: header.width,
            height: header.height,
            sum: pixels.iter().map(|p| p.sum).collect(),
            sum_sq: pixels.iter().map(|p| p.sum_sq).collect(),
            count: pixels.iter().map(|p| p.count).collect(),
            dropped: header.dropped,
            identity: header.identity,
            ranges: header.ranges,
            requested: header.requested,
            git_revision: header.git_revision,
        }
    }
}

/// The context of every error reading the film at `path`.
fn not_a_film(path: &Path) -> String {
    format!("{} is not a wavepath film", path.display())
}
