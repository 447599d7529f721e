//! The Lab Streaming Layer through liblsl, its reference implementation, loaded when a
//! command asks for LSL (`--lsl`), so that the build and every other command never need
//! it. liblsl is looked for, in order, at `EMPATHIC_LIBLSL` (a library file), under the
//! usual library names (the system's loader path), and as the copy a pip-installed
//! pylsl bundles (`site-packages/pylsl/lib/`).
//!
//! Streams are described with the XDF module's [`StreamInfo`], so an outlet states the
//! same channels and `desc` as the exported file's stream of the same name.
//!
//! - `ffi`: liblsl's C API, the crate's one module with unsafe code.

mod ffi;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use crate::xdf::{ChannelFormat, Element, StreamInfo};

/// The variable naming the liblsl library file to load.
pub const LIBRARY_VARIABLE: &str = "EMPATHIC_LIBLSL";
/// The names the system's loader is asked for, in order.
const LIBRARY_NAMES: [&str; 4] = ["liblsl.so", "liblsl.so.2", "liblsl64.so", "liblsl.dylib"];

/// What went wrong with LSL.
#[derive(Debug, thiserror::Error)]
pub enum LslError {
    #[error(
        "liblsl (the Lab Streaming Layer library) was not found: tried {tried}. Install it with \
         `pip install pylsl` (its wheel bundles liblsl) or your system's liblsl package, or set \
         {LIBRARY_VARIABLE} to the library file"
    )]
    NotFound { tried: String },
    #[error(
        "{}: {problem}; {LIBRARY_VARIABLE} must name liblsl's library file (unset, liblsl is \
         looked for elsewhere: `pip install pylsl` brings it)",
        path.display()
    )]
    Load { path: PathBuf, problem: String },
    #[error("LSL stream {stream:?}: {problem}")]
    Stream { stream: String, problem: String },
    #[error("no LSL stream named {name:?} was found within {:.1} s (is its outlet running, on this machine or LSL's resolve scope?)", timeout.as_secs_f64())]
    NotResolved { name: String, timeout: Duration },
    #[error("{count} LSL streams are named {name:?}: their source ids are {sources}")]
    Ambiguous { name: String, count: usize, sources: String },
}

/// A loaded liblsl.
#[derive(Debug, Clone)]
pub struct Lsl {
    library: Arc<ffi::Library>,
    path: PathBuf,
}

impl Lsl {
    /// Finds and loads liblsl (see the module doc for where it looks).
    pub fn load() -> Result<Self, LslError> {
        if let Some(path) = std::env::var_os(LIBRARY_VARIABLE).map(PathBuf::from) {
            return Self::load_from(&path);
        }
        let mut tried = Vec::new();
        let bundled = pylsl_library();
        let candidates = LIBRARY_NAMES.iter().map(PathBuf::from).chain(bundled);
        for candidate in candidates {
            match ffi::Library::load(&candidate) {
                Ok(library) => return Ok(Self { library, path: candidate }),
                Err(_) => tried.push(candidate.display().to_string()),
            }
        }
        if tried.len() == LIBRARY_NAMES.len() {
            tried.push("pylsl's copy (python3 finds no pylsl)".to_owned());
        }
        Err(LslError::NotFound { tried: tried.join(", ") })
    }

    /// Loads liblsl from `path`.
    pub fn load_from(path: &Path) -> Result<Self, LslError> {
        let library = ffi::Library::load(path)
            .map_err(|problem| LslError::Load { path: path.to_owned(), problem })?;
        Ok(Self { library, path: path.to_owned() })
    }

    /// The library file loaded.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// liblsl's version, e.g. 116 for 1.16.
    pub fn version(&self) -> i32 {
        self.library.version()
    }

    /// LSL's clock, in seconds; the time stamps of samples are on it.
    pub fn local_clock(&self) -> f64 {
        self.library.local_clock()
    }

    /// Opens an outlet for the stream `info` describes (float32, double64 or string
    /// channels), its `desc` copied whole.
    pub fn outlet(&self, info: &StreamInfo) -> Result<Outlet, LslError> {
        let error = |problem: String| LslError::Stream { stream: info.name.clone(), problem };
        let format = match info.format {
            ChannelFormat::Float32 => ffi::Format::Float32,
            ChannelFormat::Double64 => ffi::Format::Double64,
            ChannelFormat::String => ffi::Format::String,
            other => return Err(error(format!("{} outlets are not supported", other.name()))),
        };
        let handle = ffi::Info::new(
            &self.library,
            &info.name,
            &info.kind,
            info.channel_count,
            info.nominal_srate,
            format,
            &info.source_id,
        )
        .map_err(error)?;
        copy_children(&handle.desc(), &info.desc).map_err(error)?;
        let outlet = ffi::Outlet::new(&handle, info.channel_count).map_err(error)?;
        Ok(Outlet {
            handle: outlet,
            strings: format == ffi::Format::String,
            name: info.name.clone(),
        })
    }

    /// An inlet on the one stream named `name`, waiting up to `timeout` for it, with the
    /// stream's full description; no data flows until [`Inlet::open`] (so an outlet
    /// waiting for consumers does not count it as one before).
    pub fn inlet(&self, name: &str, timeout: Duration) -> Result<Inlet, LslError> {
        let error = |problem: String| LslError::Stream { stream: name.to_owned(), problem };
        let found =
            ffi::resolve(&self.library, "name", name, timeout.as_secs_f64()).map_err(error)?;
        let infos: Vec<StreamInfo> = found
            .iter()
            .map(|info| parse_info(&info.xml()))
            .collect::<Result<_, _>>()
            .map_err(error)?;
        let (Some(first), Some(info)) = (found.first(), infos.first()) else {
            return Err(LslError::NotResolved { name: name.to_owned(), timeout });
        };
        if found.len() > 1 {
            let sources: Vec<&str> = infos.iter().map(|i| i.source_id.as_str()).collect();
            return Err(LslError::Ambiguous {
                name: name.to_owned(),
                count: found.len(),
                sources: sources.join(", "),
            });
        }
        let inlet = ffi::Inlet::new(first, info.channel_count).map_err(error)?;
        let full = inlet.full_info(timeout.as_secs_f64()).map_err(error)?;
        let info = parse_info(&full).map_err(error)?;
        Ok(Inlet { handle: inlet, info })
    }
}

/// A stream description's XML as liblsl gives it.
fn parse_info(xml: &str) -> Result<StreamInfo, String> {
    let element =
        Element::parse(xml).map_err(|e| format!("its description does not parse: {e}"))?;
    StreamInfo::from_element(&element)
}

fn copy_children(node: &ffi::Node<'_>, element: &Element) -> Result<(), String> {
    for child in &element.children {
        if child.children.is_empty() {
            node.child_value(&child.name, &child.text)?;
        } else {
            copy_children(&node.child(&child.name)?, child)?;
        }
    }
    Ok(())
}

/// The liblsl a pip-installed pylsl bundles, found by asking `python3` where pylsl is
/// (without importing it).
fn pylsl_library() -> Option<PathBuf> {
    let script = "import importlib.util as u; s = u.find_spec('pylsl'); \
                  print(s.submodule_search_locations[0] if s else '')";
    let output = std::process::Command::new("python3").args(["-c", script]).output().ok()?;
    let folder = String::from_utf8(output.stdout).ok()?;
    let folder = Path::new(folder.trim()).join("lib");
    ["liblsl.so", "liblsl64.so", "liblsl.dylib"]
        .iter()
        .map(|name| folder.join(name))
        .find(|path| path.is_file())
}

/// An open outlet; dropping it closes the stream.
#[derive(Debug)]
pub struct Outlet {
    handle: ffi::Outlet,
    strings: bool,
    name: String,
}

impl Outlet {
    /// Whether an inlet (LabRecorder, a pylsl script) is connected.
    pub fn has_consumers(&self) -> bool {
        self.handle.have_consumers()
    }

    /// Pushes one sample of strings, stamped `stamp` on LSL's clock.
    pub fn push_strings(&self, values: &[&str], stamp: f64) -> Result<(), LslError> {
        let result = if self.strings {
            self.handle.push_strings(values, stamp)
        } else {
            Err("strings pushed to a numeric outlet".to_owned())
        };
        result.map_err(|problem| LslError::Stream { stream: self.name.clone(), problem })
    }

    /// Pushes one sample of numbers, stamped `stamp` on LSL's clock.
    pub fn push_numbers(&self, values: &[f64], stamp: f64) -> Result<(), LslError> {
        let result = if self.strings {
            Err("numbers pushed to a string outlet".to_owned())
        } else {
            self.handle.push_numbers(values, stamp)
        };
        result.map_err(|problem| LslError::Stream { stream: self.name.clone(), problem })
    }
}

/// An open inlet on a numeric stream.
#[derive(Debug)]
pub struct Inlet {
    handle: ffi::Inlet,
    info: StreamInfo,
}

impl Inlet {
    /// The stream's description as its outlet states it.
    pub fn info(&self) -> &StreamInfo {
        &self.info
    }

    /// Connects the data feed, within `timeout`: what the outlet pushes from now on is
    /// kept for [`Self::pull`].
    pub fn open(&self, timeout: Duration) -> Result<(), LslError> {
        self.handle.open(timeout.as_secs_f64()).map_err(|problem| self.error(problem))
    }

    /// The next sample within `timeout`: its stamp on the outlet's clock and its values;
    /// `None` when none came.
    pub fn pull(&self, timeout: Duration) -> Result<Option<(f64, Vec<f64>)>, LslError> {
        self.handle.pull(timeout.as_secs_f64()).map_err(|problem| self.error(problem))
    }

    /// How many seconds to add to the outlet's stamps to put them on our clock, as
    /// liblsl measures it (`time_correction`).
    pub fn time_correction(&self, timeout: Duration) -> Result<f64, LslError> {
        self.handle.time_correction(timeout.as_secs_f64()).map_err(|problem| self.error(problem))
    }

    fn error(&self, problem: String) -> LslError {
        LslError::Stream { stream: self.info.name.clone(), problem }
    }
}
