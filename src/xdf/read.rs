//! Reading a whole XDF file. Unlike pyxdf, which skips to the next Boundary chunk past
//! anything it cannot read, a broken chunk is an error naming its tag, its stream and its
//! byte offset; only a last chunk cut off by the end of the file (a recorder that was
//! stopped mid-write) is dropped, with a note saying so.

use std::ops::Range;

use super::{ChannelFormat, Element, MAGIC, Sample, StreamInfo, Tag, Values, XdfError};

/// A file read whole.
#[derive(Debug, Clone)]
pub struct XdfFile {
    /// The FileHeader's `<info>`.
    pub header: Element,
    /// The streams in the order of their headers.
    pub streams: Vec<XdfStream>,
    /// What was dropped because the file ends inside a chunk.
    pub truncated: Option<String>,
    /// Where the FileHeader chunk lies in the file.
    header_chunk: Range<usize>,
}

/// One stream of a file.
#[derive(Debug, Clone)]
pub struct XdfStream {
    pub id: u32,
    pub info: StreamInfo,
    /// The StreamHeader's whole `<info>`, as the source wrote it.
    pub header: Element,
    /// Time stamps as stored (no clock offsets applied; see [`super::clock`]).
    pub samples: Vec<Sample>,
    /// `(collection time, offset value)` of each ClockOffset chunk.
    pub clock_offsets: Vec<(f64, f64)>,
    pub footer: Option<Element>,
    /// Where this stream's chunks lie in the file, in file order.
    chunks: Vec<Range<usize>>,
}

impl XdfFile {
    /// The stream with id `id`.
    pub fn stream(&self, id: u32) -> Option<&XdfStream> {
        self.streams.iter().find(|s| s.id == id)
    }

    /// A file of the streams `ids` only: the FileHeader and those streams' chunks copied
    /// byte for byte from `bytes`, the file this was read from.
    pub fn subset(&self, bytes: &[u8], ids: &[u32]) -> Vec<u8> {
        let mut ranges: Vec<&Range<usize>> =
            self.streams.iter().filter(|s| ids.contains(&s.id)).flat_map(|s| &s.chunks).collect();
        ranges.sort_by_key(|r| r.start);
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&bytes[self.header_chunk.clone()]);
        for range in ranges {
            out.extend_from_slice(&bytes[range.clone()]);
        }
        out
    }
}

/// Reads a whole file held in memory.
pub fn read(bytes: &[u8]) -> Result<XdfFile, XdfError> {
    if !bytes.starts_with(MAGIC) {
        return Err(XdfError::NotXdf);
    }
    let mut reader = Reader { bytes, pos: MAGIC.len() };
    let mut header: Option<(Element, Range<usize>)> = None;
    let mut streams: Vec<XdfStream> = Vec::new();
    let mut truncated = None;
    while reader.pos < bytes.len() {
        let start = reader.pos;
        let chunk = match reader.chunk() {
            Ok(chunk) => chunk,
            Err(Cut(problem)) => {
                truncated = Some(format!(
                    "the file ends inside the chunk at byte {start} ({problem}): the recording \
                     was cut off there; everything before it is kept"
                ));
                break;
            }
        };
        let range = start..reader.pos;
        let error = |problem: String| XdfError::Chunk {
            tag: chunk.tag,
            stream: chunk.stream,
            offset: start as u64,
            problem,
        };
        if let Some(problem) = chunk.broken {
            return Err(XdfError::Length { offset: start as u64, problem });
        }
        if header.is_none() && chunk.tag != Tag::FileHeader {
            return Err(XdfError::NoFileHeader { found: chunk.tag });
        }
        match chunk.tag {
            Tag::FileHeader if header.is_some() => {
                return Err(error("a second FileHeader".to_owned()));
            }
            Tag::FileHeader => header = Some((xml(chunk.content).map_err(error)?, range)),
            Tag::StreamHeader => {
                let id = chunk.stream.unwrap_or_default();
                if streams.iter().any(|s| s.id == id) {
                    return Err(error(format!("stream {id} has a StreamHeader already")));
                }
                let element = xml(chunk.content).map_err(error)?;
                let info = StreamInfo::from_element(&element).map_err(error)?;
                if info.format != ChannelFormat::String && info.channel_count == 0 {
                    return Err(error("a numeric stream of 0 channels".to_owned()));
                }
                streams.push(XdfStream {
                    id,
                    info,
                    header: element,
                    samples: Vec::new(),
                    clock_offsets: Vec::new(),
                    footer: None,
                    chunks: vec![range],
                });
            }
            Tag::Samples | Tag::ClockOffset | Tag::StreamFooter => {
                let id = chunk.stream.unwrap_or_default();
                let stream = streams.iter_mut().find(|s| s.id == id).ok_or_else(|| {
                    error("no StreamHeader of this stream comes before it".into())
                })?;
                match chunk.tag {
                    Tag::Samples => {
                        let last = stream.samples.last().map_or(0.0, |s| s.stamp);
                        let samples = samples(chunk.content, &stream.info, last).map_err(error)?;
                        stream.samples.extend(samples);
                    }
                    Tag::ClockOffset => {
                        let (time, value) = clock_offset(chunk.content).map_err(error)?;
                        stream.clock_offsets.push((time, value));
                    }
                    _ => stream.footer = Some(xml(chunk.content).map_err(error)?),
                }
                stream.chunks.push(range);
            }
            Tag::Boundary | Tag::Other(_) => {}
        }
    }
    let (header, header_chunk) = header.ok_or(XdfError::Length {
        offset: MAGIC.len() as u64,
        problem: "the file holds no chunk at all (not even its FileHeader)".to_owned(),
    })?;
    Ok(XdfFile { header, streams, truncated, header_chunk })
}

/// One chunk's tag, stream id and content.
struct Chunk<'a> {
    tag: Tag,
    stream: Option<u32>,
    content: &'a [u8],
    /// What is wrong with the chunk's length (not 1, 4 or 8 bytes wide, or too short for
    /// its tag and stream id), if anything.
    broken: Option<String>,
}

/// The file ended inside a chunk.
struct Cut(String);

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], Cut> {
        let end = self.pos.checked_add(n).filter(|&end| end <= self.bytes.len());
        let end = end.ok_or_else(|| {
            Cut(format!("{n} more bytes needed, {} left", self.bytes.len() - self.pos))
        })?;
        let taken = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(taken)
    }

    fn chunk(&mut self) -> Result<Chunk<'a>, Cut> {
        let start = self.pos;
        let width = self.bytes[start];
        if !matches!(width, 1 | 4 | 8) {
            let broken = Some(format!("a length of {width} bytes (XDF allows 1, 4 or 8)"));
            return Ok(Chunk { tag: Tag::Other(0), stream: None, content: &[], broken });
        }
        let length = varlen(self.bytes, &mut self.pos).map_err(|problem| {
            self.pos = start;
            Cut(problem)
        })?;
        let length = usize::try_from(length).map_err(|_| Cut(format!("length {length}")))?;
        let body = self.take(length)?;
        let [a, b, rest @ ..] = body else {
            let broken = Some(format!("a length of {length}: too short for its tag"));
            return Ok(Chunk { tag: Tag::Other(0), stream: None, content: body, broken });
        };
        let tag = Tag::from_code(u16::from_le_bytes([*a, *b]));
        if !tag.has_stream_id() {
            return Ok(Chunk { tag, stream: None, content: rest, broken: None });
        }
        let [a, b, c, d, content @ ..] = rest else {
            let broken = Some(format!("a length of {length}: too short for its stream id"));
            return Ok(Chunk { tag, stream: None, content: rest, broken });
        };
        let id = u32::from_le_bytes([*a, *b, *c, *d]);
        Ok(Chunk { tag, stream: Some(id), content, broken: None })
    }
}

/// A variable-length integer at `*pos`, which moves past it.
fn varlen(bytes: &[u8], pos: &mut usize) -> Result<u64, String> {
    let width = *bytes.get(*pos).ok_or("no length byte")?;
    let width = usize::from(width);
    if !matches!(width, 1 | 4 | 8) {
        return Err(format!("a length of {width} bytes (XDF allows 1, 4 or 8)"));
    }
    let digits = bytes
        .get(*pos + 1..*pos + 1 + width)
        .ok_or_else(|| format!("{width} length bytes needed"))?;
    *pos += 1 + width;
    let mut le = [0_u8; 8];
    le[..width].copy_from_slice(digits);
    Ok(u64::from_le_bytes(le))
}

fn xml(content: &[u8]) -> Result<Element, String> {
    let text = std::str::from_utf8(content).map_err(|e| format!("its XML is not UTF-8: {e}"))?;
    Element::parse(text).map_err(|e| format!("its XML does not parse: {e}"))
}

fn clock_offset(content: &[u8]) -> Result<(f64, f64), String> {
    let Ok(content) = <[u8; 16]>::try_from(content) else {
        return Err(format!("{} bytes of content; a ClockOffset holds 16", content.len()));
    };
    let (time, value) = content.split_at(8);
    let number = |b: &[u8]| f64::from_le_bytes(b.try_into().unwrap_or_default());
    Ok((number(time), number(value)))
}

/// The samples of one Samples chunk; `last` is the stream's previous time stamp, from
/// which samples without their own are deduced (previous plus 1 / nominal rate).
fn samples(content: &[u8], info: &StreamInfo, mut last: f64) -> Result<Vec<Sample>, String> {
    let mut pos = 0;
    let count = varlen(content, &mut pos).map_err(|e| format!("the sample count: {e}"))?;
    let step = if info.nominal_srate > 0.0 { 1.0 / info.nominal_srate } else { 0.0 };
    let width = info.format.value_bytes();
    let min_bytes = 1 + width.map_or(info.channel_count * 2, |w| w * info.channel_count);
    if count.saturating_mul(min_bytes as u64) > content.len() as u64 {
        return Err(format!("{count} samples cannot fit in {} bytes", content.len()));
    }
    let mut samples = Vec::with_capacity(count as usize);
    for index in 0..count {
        let at = |problem: String| format!("sample {} of {count}: {problem}", index + 1);
        let stamp = match content.get(pos) {
            Some(0) => {
                pos += 1;
                last + step
            }
            Some(8) => {
                let bytes = content.get(pos + 1..pos + 9).ok_or_else(|| at("cut off".into()))?;
                pos += 9;
                f64::from_le_bytes(bytes.try_into().unwrap_or_default())
            }
            Some(other) => return Err(at(format!("time stamp size {other} (XDF allows 0 or 8)"))),
            None => return Err(at("cut off".into())),
        };
        last = stamp;
        let values = if let Some(width) = width {
            let bytes = content
                .get(pos..pos + width * info.channel_count)
                .ok_or_else(|| at("its values are cut off".into()))?;
            pos += width * info.channel_count;
            Values::Numeric(bytes.chunks_exact(width).map(|b| number(info.format, b)).collect())
        } else {
            let mut strings = Vec::with_capacity(info.channel_count);
            for _ in 0..info.channel_count {
                let length = varlen(content, &mut pos).map_err(|e| at(format!("a string: {e}")))?;
                let text = usize::try_from(length)
                    .ok()
                    .and_then(|n| content.get(pos..pos.checked_add(n)?))
                    .ok_or_else(|| at(format!("a string of {length} bytes is cut off")))?;
                pos += text.len();
                strings.push(String::from_utf8_lossy(text).into_owned());
            }
            Values::Strings(strings)
        };
        samples.push(Sample { stamp, values });
    }
    if pos != content.len() {
        return Err(format!("{} bytes after its {count} samples", content.len() - pos));
    }
    Ok(samples)
}

fn number(format: ChannelFormat, bytes: &[u8]) -> f64 {
    let mut le = [0_u8; 8];
    le[..bytes.len()].copy_from_slice(bytes);
    match format {
        ChannelFormat::Float32 => f64::from(f32::from_le_bytes([le[0], le[1], le[2], le[3]])),
        ChannelFormat::Double64 => f64::from_le_bytes(le),
        ChannelFormat::Int8 => f64::from(le[0] as i8),
        ChannelFormat::Int16 => f64::from(i16::from_le_bytes([le[0], le[1]])),
        ChannelFormat::Int32 => f64::from(i32::from_le_bytes([le[0], le[1], le[2], le[3]])),
        ChannelFormat::Int64 => i64::from_le_bytes(le) as f64,
        ChannelFormat::String => f64::NAN,
    }
}

#[cfg(test)]
#[expect(clippy::float_cmp, reason = "stamps written and read back are the same bits")]
mod tests {
    use super::*;
    use crate::xdf::XdfWriter;
    use crate::xdf::write::push_varlen;

    fn two_streams() -> Vec<u8> {
        let header = Element::new("info").with("datetime", "2026-01-01T00:00:00+0000");
        let mut writer = XdfWriter::new(Vec::new(), &header).unwrap();
        let face = StreamInfo::new("OpenFace", "OpenFace", ChannelFormat::Float32, 30.0)
            .channel("timestamp", "s")
            .channel("AU12_r", "");
        let markers =
            StreamInfo::new("events", "Markers", ChannelFormat::String, 0.0).unlabelled(1);
        writer.stream(1, &face).unwrap();
        writer.stream(2, &markers).unwrap();
        let frames: Vec<Sample> = (0..40)
            .map(|i| Sample {
                stamp: 10.0 + f64::from(i) / 30.0,
                values: Values::Numeric(vec![f64::from(i) / 30.0, 0.25 * f64::from(i % 4)]),
            })
            .collect();
        writer.samples(1, &frames[..20]).unwrap();
        writer.boundary().unwrap();
        writer
            .samples(2, &[Sample { stamp: 10.5, values: Values::Strings(vec!["step é".into()]) }])
            .unwrap();
        writer.clock_offset(1, 10.0, -0.125).unwrap();
        writer.samples(1, &frames[20..]).unwrap();
        writer.finish().unwrap()
    }

    #[test]
    fn what_is_written_reads_back_with_footers_and_channels() {
        let bytes = two_streams();
        let file = read(&bytes).unwrap();
        assert_eq!(file.header.text_at("version"), Some("1.0"));
        assert_eq!(file.truncated, None);
        let face = file.stream(1).unwrap();
        assert_eq!(face.info.channel_labels(), ["timestamp", "AU12_r"]);
        assert_eq!(face.info.desc.text_at("channels/channel/unit"), Some("s"));
        assert_eq!(face.samples.len(), 40);
        assert_eq!(face.samples[39].stamp, 10.0 + 39.0 / 30.0);
        assert_eq!(face.samples[3].values, Values::Numeric(vec![f64::from(0.1_f32), 0.75]));
        assert_eq!(face.clock_offsets, [(10.0, -0.125)]);
        let footer = face.footer.as_ref().unwrap();
        assert_eq!(footer.text_at("sample_count"), Some("40"));
        assert_eq!(footer.text_at("first_timestamp"), Some("10"));
        assert_eq!(footer.text_at("clock_offsets/offset/value"), Some("-0.125"));
        let markers = file.stream(2).unwrap();
        assert_eq!(markers.samples[0].values, Values::Strings(vec!["step é".into()]));
        assert_eq!(markers.footer.as_ref().unwrap().text_at("sample_count"), Some("1"));
    }

    #[test]
    fn a_subset_copies_the_chosen_streams_byte_for_byte() {
        let bytes = two_streams();
        let file = read(&bytes).unwrap();
        let only_markers = read(&file.subset(&bytes, &[2])).unwrap();
        assert_eq!(only_markers.streams.len(), 1);
        assert_eq!(only_markers.streams[0].samples, file.stream(2).unwrap().samples);
        assert_eq!(only_markers.header, file.header);
    }

    /// A chunk by hand: `[NumLengthBytes][Length][Tag][StreamId][content]`.
    fn chunk(tag: u16, stream: Option<u32>, content: &[u8], width: u8) -> Vec<u8> {
        let length = 2 + stream.map_or(0, |_| 4) + content.len();
        let mut out = vec![width];
        out.extend_from_slice(&(length as u64).to_le_bytes()[..usize::from(width)]);
        out.extend_from_slice(&tag.to_le_bytes());
        if let Some(id) = stream {
            out.extend_from_slice(&id.to_le_bytes());
        }
        out.extend_from_slice(content);
        out
    }

    fn file_of(chunks: &[Vec<u8>]) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend(chunk(1, None, b"<info><version>1.0</version></info>", 1));
        for c in chunks {
            out.extend_from_slice(c);
        }
        out
    }

    #[test]
    fn every_length_width_and_deduced_stamps_read_as_the_specification_says() {
        let header = b"<info><name>x</name><type>EEG</type><channel_count>2</channel_count>\
            <channel_format>int16</channel_format><nominal_srate>100</nominal_srate></info>";
        // Three samples: the first stamped, the next two deduced at 1/100 s steps.
        let mut samples = Vec::new();
        push_varlen(&mut samples, 3);
        samples.push(8);
        samples.extend_from_slice(&5.0_f64.to_le_bytes());
        samples.extend_from_slice(&[1, 0, 0xff, 0xff]);
        samples.extend_from_slice(&[0, 2, 0, 3, 0]);
        samples.extend_from_slice(&[0, 4, 0, 0, 0x80]);
        let bytes = file_of(&[chunk(2, Some(7), header, 4), chunk(3, Some(7), &samples, 8)]);
        let file = read(&bytes).unwrap();
        let stream = file.stream(7).unwrap();
        let stamps: Vec<f64> = stream.samples.iter().map(|s| s.stamp).collect();
        assert_eq!(stamps, [5.0, 5.01, 5.02]);
        assert_eq!(stream.samples[0].values, Values::Numeric(vec![1.0, -1.0]));
        assert_eq!(stream.samples[2].values, Values::Numeric(vec![4.0, -32768.0]));
    }

    #[test]
    fn broken_chunks_are_named_with_their_offset() {
        let header = b"<info><name>x</name><type>EEG</type><channel_count>1</channel_count>\
            <channel_format>float32</channel_format><nominal_srate>0</nominal_srate></info>";
        let error = |chunks: &[Vec<u8>]| read(&file_of(chunks)).unwrap_err().to_string();
        // The FileHeader chunk is 4 + 2 + 2 + 35 bytes: the next chunk starts at 43.
        let stream_header = chunk(2, Some(1), header, 4);
        let samples_at = 43 + stream_header.len();
        assert_eq!(
            error(&[stream_header.clone(), chunk(3, Some(1), &[1, 2, 0, 0], 1)]),
            format!(
                "the Samples chunk of stream 1 at byte {samples_at}: 2 samples cannot fit in 4 bytes"
            )
        );
        assert_eq!(
            error(&[chunk(3, Some(4), &[1, 0], 1)]),
            "the Samples chunk of stream 4 at byte 43: no StreamHeader of this stream comes \
             before it"
        );
        assert!(
            error(&[chunk(2, Some(1), b"<info><name>", 1)]).starts_with(
                "the StreamHeader chunk of stream 1 at byte 43: its XML does not parse"
            )
        );
        assert_eq!(
            error(&[stream_header.clone(), chunk(4, Some(1), &[0; 12], 1)]),
            format!(
                "the ClockOffset chunk of stream 1 at byte {samples_at}: 12 bytes of content; a \
                 ClockOffset holds 16"
            )
        );
        assert_eq!(
            error(&[vec![3, 0, 0, 0]]),
            "the chunk at byte 43: a length of 3 bytes (XDF allows 1, 4 or 8)"
        );
        let mut stamped = vec![1, 1, 9];
        stamped.extend_from_slice(&[0; 12]);
        assert!(
            error(&[stream_header, chunk(3, Some(1), &stamped, 1)])
                .ends_with("sample 1 of 1: time stamp size 9 (XDF allows 0 or 8)")
        );
        assert_eq!(read(b"XDF").unwrap_err(), XdfError::NotXdf);
        let mut no_header = MAGIC.to_vec();
        no_header.extend(chunk(5, None, &crate::xdf::BOUNDARY, 1));
        assert_eq!(read(&no_header).unwrap_err(), XdfError::NoFileHeader { found: Tag::Boundary });
    }

    #[test]
    fn a_file_cut_off_mid_chunk_keeps_what_came_before_with_a_note() {
        let bytes = two_streams();
        let whole = read(&bytes).unwrap();
        let mut cut_inside = 0;
        for cut in whole.header_chunk.end..bytes.len() {
            let file = read(&bytes[..cut]).unwrap();
            if let Some(note) = &file.truncated {
                assert!(note.starts_with("the file ends inside the chunk at byte"), "{note}");
                cut_inside += 1;
            }
            for stream in &file.streams {
                let all = &whole.stream(stream.id).unwrap().samples;
                assert_eq!(stream.samples, all[..stream.samples.len()], "cut at {cut}");
            }
        }
        assert!(cut_inside > bytes.len() / 2);
        let nearly = read(&bytes[..bytes.len() - 1]).unwrap();
        assert_eq!(nearly.stream(1).unwrap().samples.len(), 40);
        assert!(nearly.stream(2).unwrap().footer.is_none());
    }
}
