//! Writing an XDF file chunk by chunk; [`XdfWriter::finish`] adds each stream's footer.

use std::collections::BTreeMap;
use std::io::{self, Write};

use super::{BOUNDARY, ChannelFormat, Element, MAGIC, Sample, StreamInfo, Tag, Values};

/// Writes an XDF file: the file header first, then streams' headers, samples and clock
/// offsets in any order, the footers last.
#[derive(Debug)]
pub struct XdfWriter<W: Write> {
    out: W,
    streams: BTreeMap<u32, Written>,
}

/// What a footer says of a stream, gathered while writing it.
#[derive(Debug)]
struct Written {
    format: ChannelFormat,
    channels: usize,
    first: Option<f64>,
    last: Option<f64>,
    count: u64,
    offsets: Vec<(f64, f64)>,
}

impl<W: Write> XdfWriter<W> {
    /// Starts a file whose FileHeader holds `header` (an `<info>` element; its
    /// `<version>` is set to 1.0 first).
    pub fn new(mut out: W, header: &Element) -> io::Result<Self> {
        out.write_all(MAGIC)?;
        let mut info = Element::new("info").with("version", "1.0");
        info.children.extend(header.children.iter().filter(|c| c.name != "version").cloned());
        let mut writer = Self { out, streams: BTreeMap::new() };
        writer.chunk(Tag::FileHeader, None, info.to_document().as_bytes())?;
        Ok(writer)
    }

    /// Declares stream `id`.
    pub fn stream(&mut self, id: u32, info: &StreamInfo) -> io::Result<()> {
        if self.streams.contains_key(&id) {
            return Err(invalid(format!("stream {id} is declared twice")));
        }
        let written = Written {
            format: info.format,
            channels: info.channel_count,
            first: None,
            last: None,
            count: 0,
            offsets: Vec::new(),
        };
        self.streams.insert(id, written);
        self.chunk(Tag::StreamHeader, Some(id), info.to_element().to_document().as_bytes())
    }

    /// Writes a Samples chunk of stream `id`, every sample with its time stamp.
    pub fn samples(&mut self, id: u32, samples: &[Sample]) -> io::Result<()> {
        if samples.is_empty() {
            return Ok(());
        }
        let stream = self.streams.get_mut(&id).ok_or_else(|| undeclared(id))?;
        let mut content = Vec::with_capacity(samples.len() * (9 + stream.channels * 4));
        push_varlen(&mut content, samples.len() as u64);
        for sample in samples {
            if sample.values.len() != stream.channels {
                return Err(invalid(format!(
                    "a sample of stream {id} has {} values; the stream has {} channels",
                    sample.values.len(),
                    stream.channels
                )));
            }
            content.push(8);
            content.extend_from_slice(&sample.stamp.to_le_bytes());
            push_values(&mut content, stream.format, &sample.values)
                .map_err(|problem| invalid(format!("stream {id}: {problem}")))?;
        }
        stream.first.get_or_insert(samples[0].stamp);
        stream.last = samples.last().map(|s| s.stamp);
        stream.count += samples.len() as u64;
        self.chunk(Tag::Samples, Some(id), &content)
    }

    /// Writes a ClockOffset chunk: at `time` (on the stream's clock) the stream's clock
    /// was `value` seconds behind the recording's.
    pub fn clock_offset(&mut self, id: u32, time: f64, value: f64) -> io::Result<()> {
        let stream = self.streams.get_mut(&id).ok_or_else(|| undeclared(id))?;
        stream.offsets.push((time, value));
        let mut content = Vec::with_capacity(16);
        content.extend_from_slice(&time.to_le_bytes());
        content.extend_from_slice(&value.to_le_bytes());
        self.chunk(Tag::ClockOffset, Some(id), &content)
    }

    /// Writes a Boundary chunk.
    pub fn boundary(&mut self) -> io::Result<()> {
        self.chunk(Tag::Boundary, None, &BOUNDARY)
    }

    /// Copies a whole chunk read from another file, byte for byte.
    pub fn raw_chunk(&mut self, chunk: &[u8]) -> io::Result<()> {
        self.out.write_all(chunk)
    }

    /// Writes every stream's footer (first and last time stamp, sample count, clock
    /// offsets) and hands the output back.
    pub fn finish(mut self) -> io::Result<W> {
        let streams = std::mem::take(&mut self.streams);
        for (id, stream) in streams {
            let mut offsets = Element::new("clock_offsets");
            for (time, value) in &stream.offsets {
                offsets
                    .children
                    .push(Element::new("offset").with("time", time).with("value", value));
            }
            let footer = Element::new("info")
                .with("first_timestamp", stream.first.unwrap_or(0.0))
                .with("last_timestamp", stream.last.unwrap_or(0.0))
                .with("sample_count", stream.count)
                .with_child(offsets);
            self.chunk(Tag::StreamFooter, Some(id), footer.to_document().as_bytes())?;
        }
        self.out.flush()?;
        Ok(self.out)
    }

    fn chunk(&mut self, tag: Tag, stream: Option<u32>, content: &[u8]) -> io::Result<()> {
        let id_bytes = if stream.is_some() { 4 } else { 0 };
        let mut head = Vec::with_capacity(15);
        push_varlen(&mut head, (2 + id_bytes + content.len()) as u64);
        head.extend_from_slice(&tag.code().to_le_bytes());
        if let Some(id) = stream {
            head.extend_from_slice(&id.to_le_bytes());
        }
        self.out.write_all(&head)?;
        self.out.write_all(content)
    }
}

/// Appends a variable-length integer: 1, 4 or 8 bytes after a byte saying which.
pub fn push_varlen(out: &mut Vec<u8>, value: u64) {
    if let Ok(byte) = u8::try_from(value) {
        out.extend_from_slice(&[1, byte]);
    } else if let Ok(word) = u32::try_from(value) {
        out.push(4);
        out.extend_from_slice(&word.to_le_bytes());
    } else {
        out.push(8);
        out.extend_from_slice(&value.to_le_bytes());
    }
}

fn push_values(out: &mut Vec<u8>, format: ChannelFormat, values: &Values) -> Result<(), String> {
    match (format, values) {
        (ChannelFormat::String, Values::Strings(strings)) => {
            for value in strings {
                push_varlen(out, value.len() as u64);
                out.extend_from_slice(value.as_bytes());
            }
        }
        (ChannelFormat::String, Values::Numeric(_)) => {
            return Err("numbers given for a string stream".to_owned());
        }
        (_, Values::Strings(_)) => return Err("strings given for a numeric stream".to_owned()),
        (format, Values::Numeric(numbers)) => {
            for &value in numbers {
                match format {
                    ChannelFormat::Float32 => out.extend_from_slice(&(value as f32).to_le_bytes()),
                    ChannelFormat::Double64 => out.extend_from_slice(&value.to_le_bytes()),
                    ChannelFormat::Int8 => out.extend_from_slice(&(value as i8).to_le_bytes()),
                    ChannelFormat::Int16 => out.extend_from_slice(&(value as i16).to_le_bytes()),
                    ChannelFormat::Int32 => out.extend_from_slice(&(value as i32).to_le_bytes()),
                    ChannelFormat::Int64 => out.extend_from_slice(&(value as i64).to_le_bytes()),
                    ChannelFormat::String => {}
                }
            }
        }
    }
    Ok(())
}

fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

fn undeclared(id: u32) -> io::Error {
    invalid(format!("stream {id} was not declared"))
}
