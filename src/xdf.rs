//! XDF 1.0, the Extensible Data Format that LabRecorder writes and pyxdf, MNE-Python
//! and EEGLAB read (sccn/xdf's specification): a file is the magic `XDF:` followed by
//! chunks of `[NumLengthBytes][Length][Tag][Content]`.
//!
//! ```text
//! tag 1 FileHeader    XML <info><version>1.0</version>...</info>
//! tag 2 StreamHeader  [StreamId u32] XML <info><name>...<desc>...</desc></info>
//! tag 3 Samples       [StreamId u32][NumSamples varlen] per sample:
//!                     [0 | 8][f64 time stamp, if 8] values (strings: varlen length, bytes)
//! tag 4 ClockOffset   [StreamId u32][CollectionTime f64][OffsetValue f64]
//! tag 5 Boundary      16 fixed bytes, so a reader can resynchronise
//! tag 6 StreamFooter  [StreamId u32] XML <info><first_timestamp>...</info>
//! ```
//! Lengths and counts are variable-length integers: one byte saying 1, 4 or 8, then the
//! number in that many little-endian bytes. All numbers are little-endian.
//!
//! - [`xml`]: the small element trees of headers and footers.
//! - [`write`](mod@write): writing a file chunk by chunk.
//! - [`read`](mod@read): reading a whole file, every broken chunk named with its offset.
//! - [`clock`]: clock offsets applied to time stamps as pyxdf applies them.
//! - `error`: what is wrong with a file, naming the chunk and its byte offset.

pub mod clock;
pub mod read;
pub mod write;
pub mod xml;

mod error;

pub use error::XdfError;
pub use read::{XdfFile, XdfStream};
pub use write::XdfWriter;
pub use xml::Element;

/// The bytes every XDF file starts with.
pub const MAGIC: &[u8; 4] = b"XDF:";

/// The content of every Boundary chunk (the specification's fixed UUID).
pub const BOUNDARY: [u8; 16] = [
    0x43, 0xA5, 0x46, 0xDC, 0xCB, 0xF5, 0x41, 0x0F, 0xB3, 0x0E, 0xD5, 0x46, 0x73, 0x83, 0xCB, 0xE4,
];

/// What a chunk holds, by its tag.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tag {
    FileHeader,
    StreamHeader,
    Samples,
    ClockOffset,
    Boundary,
    StreamFooter,
    /// A tag the specification does not define; readers skip such chunks.
    Other(u16),
}

impl Tag {
    pub fn from_code(code: u16) -> Self {
        match code {
            1 => Self::FileHeader,
            2 => Self::StreamHeader,
            3 => Self::Samples,
            4 => Self::ClockOffset,
            5 => Self::Boundary,
            6 => Self::StreamFooter,
            other => Self::Other(other),
        }
    }

    pub fn code(self) -> u16 {
        match self {
            Self::FileHeader => 1,
            Self::StreamHeader => 2,
            Self::Samples => 3,
            Self::ClockOffset => 4,
            Self::Boundary => 5,
            Self::StreamFooter => 6,
            Self::Other(code) => code,
        }
    }

    /// Whether the chunk's content starts with a stream id.
    pub fn has_stream_id(self) -> bool {
        matches!(self, Self::StreamHeader | Self::Samples | Self::ClockOffset | Self::StreamFooter)
    }
}

impl std::fmt::Display for Tag {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::FileHeader => f.write_str("FileHeader"),
            Self::StreamHeader => f.write_str("StreamHeader"),
            Self::Samples => f.write_str("Samples"),
            Self::ClockOffset => f.write_str("ClockOffset"),
            Self::Boundary => f.write_str("Boundary"),
            Self::StreamFooter => f.write_str("StreamFooter"),
            Self::Other(code) => write!(f, "tag-{code}"),
        }
    }
}

/// How a stream's values are stored (`channel_format` in its header).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChannelFormat {
    Float32,
    Double64,
    String,
    Int8,
    Int16,
    Int32,
    Int64,
}

impl ChannelFormat {
    pub const ALL: [Self; 7] = [
        Self::Float32,
        Self::Double64,
        Self::String,
        Self::Int8,
        Self::Int16,
        Self::Int32,
        Self::Int64,
    ];

    /// The name in stream headers.
    pub fn name(self) -> &'static str {
        match self {
            Self::Float32 => "float32",
            Self::Double64 => "double64",
            Self::String => "string",
            Self::Int8 => "int8",
            Self::Int16 => "int16",
            Self::Int32 => "int32",
            Self::Int64 => "int64",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }

    /// Bytes per value of a numeric format; `None` for strings.
    pub fn value_bytes(self) -> Option<usize> {
        match self {
            Self::Int8 => Some(1),
            Self::Int16 => Some(2),
            Self::Float32 | Self::Int32 => Some(4),
            Self::Double64 | Self::Int64 => Some(8),
            Self::String => None,
        }
    }
}

/// The values of one sample, one per channel.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// Numeric channels, whatever their stored format, as `f64` (exact for every format
    /// but `int64` beyond 2^53).
    Numeric(Vec<f64>),
    Strings(Vec<String>),
}

impl Values {
    pub fn len(&self) -> usize {
        match self {
            Self::Numeric(values) => values.len(),
            Self::Strings(values) => values.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One sample of a stream: its time stamp (seconds) and values.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub stamp: f64,
    pub values: Values,
}

/// A stream's header facts: what `<info>` holds besides its description.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamInfo {
    pub name: String,
    /// The content type (`type`): `Markers`, `EEG`, ...
    pub kind: String,
    pub channel_count: usize,
    /// Samples per second; 0 for irregular streams such as markers.
    pub nominal_srate: f64,
    pub format: ChannelFormat,
    pub source_id: String,
    /// `<desc>`: channels, acquisition and anything else the source states.
    pub desc: Element,
}

impl StreamInfo {
    /// A stream with channels labelled `labels` (and each unit, when it has one) in
    /// `desc/channels`, as the XDF meta-data conventions lay them out.
    pub fn new(name: &str, kind: &str, format: ChannelFormat, nominal_srate: f64) -> Self {
        Self {
            name: name.to_owned(),
            kind: kind.to_owned(),
            channel_count: 0,
            nominal_srate,
            format,
            source_id: String::new(),
            desc: Element::new("desc"),
        }
    }

    /// Adds a labelled channel (`unit` empty when it has none).
    pub fn channel(mut self, label: &str, unit: &str) -> Self {
        let mut channel = Element::new("channel").with("label", label);
        if !unit.is_empty() {
            channel = channel.with("unit", unit);
        }
        self.desc.child_mut("channels").children.push(channel);
        self.channel_count += 1;
        self
    }

    /// Sets the channel count of a stream without labelled channels.
    pub fn unlabelled(mut self, channels: usize) -> Self {
        self.channel_count = channels;
        self
    }

    /// The labels of `desc/channels`, in order.
    pub fn channel_labels(&self) -> Vec<&str> {
        self.desc.child("channels").map_or_else(Vec::new, |channels| {
            channels.children_named("channel").map(|c| c.text_at("label").unwrap_or("")).collect()
        })
    }

    /// The `<info>` element of a StreamHeader chunk.
    pub fn to_element(&self) -> Element {
        Element::new("info")
            .with("name", &self.name)
            .with("type", &self.kind)
            .with("channel_count", self.channel_count)
            .with("channel_format", self.format.name())
            .with("source_id", &self.source_id)
            .with("nominal_srate", self.nominal_srate)
            .with("version", "1.1")
            .with_child(self.desc.clone())
    }

    /// Reads the facts of an `<info>` element; the error names the field.
    pub fn from_element(info: &Element) -> Result<Self, String> {
        let field = |name: &str| {
            info.text_at(name).ok_or_else(|| format!("the stream header has no <{name}>"))
        };
        let channel_count = field("channel_count")?.parse().map_err(|_| {
            format!("<channel_count> {:?} is not a count", info.text_at("channel_count"))
        })?;
        let format_name = field("channel_format")?;
        let format = ChannelFormat::from_name(format_name).ok_or_else(|| {
            format!("<channel_format> {format_name:?} is not one of XDF's formats")
        })?;
        let nominal_srate = field("nominal_srate")?
            .parse::<f64>()
            .ok()
            .filter(|r| r.is_finite() && *r >= 0.0)
            .ok_or_else(|| {
                format!("<nominal_srate> {:?} is not a rate", info.text_at("nominal_srate"))
            })?;
        Ok(Self {
            name: info.text_at("name").unwrap_or("").to_owned(),
            kind: info.text_at("type").unwrap_or("").to_owned(),
            channel_count,
            nominal_srate,
            format,
            source_id: info.text_at("source_id").unwrap_or("").to_owned(),
            desc: info.child("desc").cloned().unwrap_or_else(|| Element::new("desc")),
        })
    }
}
