//! liblsl's C API (`lsl_c.h`), loaded at run time: the one module of the crate with
//! `unsafe` code.
//!
//! Calling a C library is unsafe in Rust whatever the library; this module keeps every
//! such call behind a safe type. Each function pointer is looked up by its name in the
//! loaded library with the signature the liblsl headers give it (`outlet.h`, `inlet.h`,
//! `resolver.h`, `streaminfo.h`, `xml.h`, `common.h`, as of liblsl 1.14 to 1.16); the
//! library is kept loaded as long as any handle made from it lives. Handles are freed
//! once, on drop, with the matching `lsl_destroy_*`.
#![expect(unsafe_code, reason = "calls into liblsl, a C library loaded at run time")]

use std::ffi::{CStr, CString, c_char, c_double, c_void};
use std::path::Path;
use std::sync::Arc;

/// `lsl_channel_format_t`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum Format {
    Float32 = 1,
    Double64 = 2,
    String = 3,
}

type Handle = *mut c_void;

/// The functions of liblsl this crate calls.
#[derive(Debug)]
struct Functions {
    library_version: unsafe extern "C" fn() -> i32,
    local_clock: unsafe extern "C" fn() -> c_double,
    create_streaminfo: unsafe extern "C" fn(
        *const c_char,
        *const c_char,
        i32,
        c_double,
        i32,
        *const c_char,
    ) -> Handle,
    destroy_streaminfo: unsafe extern "C" fn(Handle),
    get_desc: unsafe extern "C" fn(Handle) -> Handle,
    append_child: unsafe extern "C" fn(Handle, *const c_char) -> Handle,
    append_child_value: unsafe extern "C" fn(Handle, *const c_char, *const c_char) -> Handle,
    get_xml: unsafe extern "C" fn(Handle) -> *mut c_char,
    destroy_string: unsafe extern "C" fn(*mut c_char),
    create_outlet: unsafe extern "C" fn(Handle, i32, i32) -> Handle,
    destroy_outlet: unsafe extern "C" fn(Handle),
    have_consumers: unsafe extern "C" fn(Handle) -> i32,
    push_sample_dtp: unsafe extern "C" fn(Handle, *const c_double, c_double, i32) -> i32,
    push_sample_strtp: unsafe extern "C" fn(Handle, *const *const c_char, c_double, i32) -> i32,
    resolve_byprop:
        unsafe extern "C" fn(*mut Handle, u32, *const c_char, *const c_char, i32, c_double) -> i32,
    create_inlet: unsafe extern "C" fn(Handle, i32, i32, i32) -> Handle,
    destroy_inlet: unsafe extern "C" fn(Handle),
    get_fullinfo: unsafe extern "C" fn(Handle, c_double, *mut i32) -> Handle,
    open_stream: unsafe extern "C" fn(Handle, c_double, *mut i32),
    time_correction: unsafe extern "C" fn(Handle, c_double, *mut i32) -> c_double,
    pull_sample_d: unsafe extern "C" fn(Handle, *mut c_double, i32, c_double, *mut i32) -> c_double,
}

/// A loaded liblsl.
#[derive(Debug)]
pub struct Library {
    functions: Functions,
    // Dropped last: the function pointers above point into it.
    _library: libloading::Library,
}

impl Library {
    /// Loads the library at `path` (a file name alone is looked up as the system's
    /// loader does) and finds every function this crate calls.
    pub fn load(path: &Path) -> Result<Arc<Self>, String> {
        // SAFETY: loading runs the library's initialisers; liblsl's only set up its
        // configuration and logging. The path is one the user or the search chose.
        let library = unsafe { libloading::Library::new(path) }.map_err(|e| e.to_string())?;
        macro_rules! function {
            ($name:literal) => {{
                // SAFETY: the field's type is the C signature liblsl's headers declare
                // for this name.
                let symbol = unsafe { library.get(concat!($name, "\0").as_bytes()) }
                    .map_err(|e| format!("{} has no {}: {e}", path.display(), $name))?;
                *symbol
            }};
        }
        let functions = Functions {
            library_version: function!("lsl_library_version"),
            local_clock: function!("lsl_local_clock"),
            create_streaminfo: function!("lsl_create_streaminfo"),
            destroy_streaminfo: function!("lsl_destroy_streaminfo"),
            get_desc: function!("lsl_get_desc"),
            append_child: function!("lsl_append_child"),
            append_child_value: function!("lsl_append_child_value"),
            get_xml: function!("lsl_get_xml"),
            destroy_string: function!("lsl_destroy_string"),
            create_outlet: function!("lsl_create_outlet"),
            destroy_outlet: function!("lsl_destroy_outlet"),
            have_consumers: function!("lsl_have_consumers"),
            push_sample_dtp: function!("lsl_push_sample_dtp"),
            push_sample_strtp: function!("lsl_push_sample_strtp"),
            resolve_byprop: function!("lsl_resolve_byprop"),
            create_inlet: function!("lsl_create_inlet"),
            destroy_inlet: function!("lsl_destroy_inlet"),
            get_fullinfo: function!("lsl_get_fullinfo"),
            open_stream: function!("lsl_open_stream"),
            time_correction: function!("lsl_time_correction"),
            pull_sample_d: function!("lsl_pull_sample_d"),
        };
        Ok(Arc::new(Self { functions, _library: library }))
    }

    /// liblsl's version, e.g. 116 for 1.16.
    pub fn version(&self) -> i32 {
        // SAFETY: takes nothing, returns a number.
        unsafe { (self.functions.library_version)() }
    }

    /// LSL's clock: seconds of the machine's steady clock.
    pub fn local_clock(&self) -> f64 {
        // SAFETY: takes nothing, returns a number.
        unsafe { (self.functions.local_clock)() }
    }
}

/// Text for C: the error names what held a NUL byte.
fn c_text(text: &str) -> Result<CString, String> {
    CString::new(text).map_err(|_| format!("{text:?} holds a NUL byte"))
}

/// A stream description (`lsl_streaminfo`).
#[derive(Debug)]
pub struct Info {
    library: Arc<Library>,
    handle: Handle,
}

/// An element of a description (`lsl_xml_ptr`); lives as long as its [`Info`].
#[derive(Debug, Clone, Copy)]
pub struct Node<'a> {
    info: &'a Info,
    handle: Handle,
}

impl Info {
    pub fn new(
        library: &Arc<Library>,
        name: &str,
        kind: &str,
        channels: usize,
        rate: f64,
        format: Format,
        source_id: &str,
    ) -> Result<Self, String> {
        let (name, kind, source_id) = (c_text(name)?, c_text(kind)?, c_text(source_id)?);
        let channels = i32::try_from(channels).map_err(|_| "too many channels".to_owned())?;
        // SAFETY: the strings are valid NUL-terminated text for the call's duration;
        // liblsl copies them.
        let handle = unsafe {
            (library.functions.create_streaminfo)(
                name.as_ptr(),
                kind.as_ptr(),
                channels,
                rate,
                format as i32,
                source_id.as_ptr(),
            )
        };
        if handle.is_null() {
            return Err("liblsl could not create the stream description".to_owned());
        }
        Ok(Self { library: Arc::clone(library), handle })
    }

    /// The `<desc>` element.
    pub fn desc(&self) -> Node<'_> {
        // SAFETY: the handle is a live streaminfo; the element belongs to it.
        Node { info: self, handle: unsafe { (self.library.functions.get_desc)(self.handle) } }
    }

    /// The whole description as XML.
    pub fn xml(&self) -> String {
        // SAFETY: the handle is a live streaminfo; liblsl returns a new string that we
        // copy and hand back to it.
        unsafe {
            let text = (self.library.functions.get_xml)(self.handle);
            if text.is_null() {
                return String::new();
            }
            let copy = CStr::from_ptr(text).to_string_lossy().into_owned();
            (self.library.functions.destroy_string)(text);
            copy
        }
    }
}

impl Node<'_> {
    /// Appends an empty child element.
    pub fn child(&self, name: &str) -> Result<Self, String> {
        let name = c_text(name)?;
        // SAFETY: a live element of a live streaminfo; liblsl copies the name.
        let handle =
            unsafe { (self.info.library.functions.append_child)(self.handle, name.as_ptr()) };
        Ok(Self { info: self.info, handle })
    }

    /// Appends a child element holding `value`.
    pub fn child_value(&self, name: &str, value: &str) -> Result<(), String> {
        let (name, value) = (c_text(name)?, c_text(value)?);
        // SAFETY: as for `child`; liblsl copies both strings.
        unsafe {
            (self.info.library.functions.append_child_value)(
                self.handle,
                name.as_ptr(),
                value.as_ptr(),
            );
        }
        Ok(())
    }
}

impl Drop for Info {
    fn drop(&mut self) {
        // SAFETY: made by lsl_create_streaminfo, lsl_resolve_byprop or
        // lsl_get_fullinfo, destroyed once.
        unsafe { (self.library.functions.destroy_streaminfo)(self.handle) }
    }
}

/// An outlet (`lsl_outlet`).
#[derive(Debug)]
pub struct Outlet {
    library: Arc<Library>,
    handle: Handle,
    channels: usize,
}

// SAFETY: liblsl's outlets may be used from any thread, also at once (its
// documentation: "all functions of an outlet are thread-safe").
unsafe impl Send for Outlet {}
// SAFETY: as for Send.
unsafe impl Sync for Outlet {}

impl Outlet {
    pub fn new(info: &Info, channels: usize) -> Result<Self, String> {
        // SAFETY: a live streaminfo, which the outlet copies; chunking by push and a
        // buffer of 360 s (liblsl's default).
        let handle = unsafe { (info.library.functions.create_outlet)(info.handle, 0, 360) };
        if handle.is_null() {
            return Err("liblsl could not create the outlet".to_owned());
        }
        Ok(Self { library: Arc::clone(&info.library), handle, channels })
    }

    pub fn have_consumers(&self) -> bool {
        // SAFETY: a live outlet.
        unsafe { (self.library.functions.have_consumers)(self.handle) != 0 }
    }

    /// Pushes one sample of numbers stamped `stamp` (LSL clock), sent at once.
    pub fn push_numbers(&self, values: &[f64], stamp: f64) -> Result<(), String> {
        if values.len() != self.channels {
            return Err(format!("{} values for {} channels", values.len(), self.channels));
        }
        // SAFETY: a live outlet of `channels` double channels and as many values.
        let code = unsafe {
            (self.library.functions.push_sample_dtp)(self.handle, values.as_ptr(), stamp, 1)
        };
        check(code)
    }

    /// Pushes one sample of strings stamped `stamp` (LSL clock), sent at once.
    pub fn push_strings(&self, values: &[&str], stamp: f64) -> Result<(), String> {
        if values.len() != self.channels {
            return Err(format!("{} values for {} channels", values.len(), self.channels));
        }
        let texts = values.iter().map(|v| c_text(v)).collect::<Result<Vec<_>, _>>()?;
        let pointers: Vec<*const c_char> = texts.iter().map(|t| t.as_ptr()).collect();
        // SAFETY: a live outlet of `channels` string channels and as many valid
        // NUL-terminated strings, which liblsl copies.
        let code = unsafe {
            (self.library.functions.push_sample_strtp)(self.handle, pointers.as_ptr(), stamp, 1)
        };
        check(code)
    }
}

impl Drop for Outlet {
    fn drop(&mut self) {
        // SAFETY: made by lsl_create_outlet, destroyed once.
        unsafe { (self.library.functions.destroy_outlet)(self.handle) }
    }
}

/// liblsl's error codes (`lsl_error_code_t`) as text.
fn check(code: i32) -> Result<(), String> {
    match code {
        0.. => Ok(()),
        -1 => Err("the operation timed out".to_owned()),
        -2 => Err("the stream has been lost".to_owned()),
        -3 => Err("an argument was wrong".to_owned()),
        _ => Err(format!("liblsl failed (error code {code})")),
    }
}

/// The streams on the network whose `property` (`name`, `type`, ...) is `value`, after
/// waiting up to `timeout_s` for at least one.
pub fn resolve(
    library: &Arc<Library>,
    property: &str,
    value: &str,
    timeout_s: f64,
) -> Result<Vec<Info>, String> {
    let (property, value) = (c_text(property)?, c_text(value)?);
    let mut found: Vec<Handle> = vec![std::ptr::null_mut(); 64];
    // SAFETY: a buffer of 64 handles, as its size says; liblsl fills the first `n`.
    let n = unsafe {
        (library.functions.resolve_byprop)(
            found.as_mut_ptr(),
            64,
            property.as_ptr(),
            value.as_ptr(),
            1,
            timeout_s,
        )
    };
    check(n)?;
    found.truncate(usize::try_from(n).unwrap_or(0));
    Ok(found.into_iter().map(|handle| Info { library: Arc::clone(library), handle }).collect())
}

/// An inlet (`lsl_inlet`).
#[derive(Debug)]
pub struct Inlet {
    library: Arc<Library>,
    handle: Handle,
    channels: usize,
}

// SAFETY: an inlet is used by one thread at a time (it is moved to the reading thread);
// liblsl allows that.
unsafe impl Send for Inlet {}

impl Inlet {
    /// An inlet on a resolved stream of `channels` channels, buffering up to 360 s,
    /// recovering when the outlet comes back; its data flows once [`Self::open`] or a
    /// pull connected it.
    pub fn new(info: &Info, channels: usize) -> Result<Self, String> {
        // SAFETY: a live streaminfo, which the inlet copies.
        let handle = unsafe { (info.library.functions.create_inlet)(info.handle, 360, 0, 1) };
        if handle.is_null() {
            return Err("liblsl could not create the inlet".to_owned());
        }
        Ok(Self { library: Arc::clone(&info.library), handle, channels })
    }

    /// Connects the data feed: samples pushed from now on are buffered for pulling.
    pub fn open(&self, timeout_s: f64) -> Result<(), String> {
        let mut code = 0;
        // SAFETY: a live inlet and a place for the error code.
        unsafe { (self.library.functions.open_stream)(self.handle, timeout_s, &raw mut code) };
        check(code)
    }

    /// The stream's full description as XML (with its `desc`).
    pub fn full_info(&self, timeout_s: f64) -> Result<String, String> {
        let mut code = 0;
        // SAFETY: a live inlet; the returned streaminfo is ours to destroy.
        let handle =
            unsafe { (self.library.functions.get_fullinfo)(self.handle, timeout_s, &raw mut code) };
        check(code)?;
        if handle.is_null() {
            return Err("liblsl gave no stream description".to_owned());
        }
        Ok(Info { library: Arc::clone(&self.library), handle }.xml())
    }

    /// The next sample within `timeout_s`: its stamp (the outlet's clock) and values;
    /// `None` when none came.
    pub fn pull(&self, timeout_s: f64) -> Result<Option<(f64, Vec<f64>)>, String> {
        let mut values = vec![0.0; self.channels];
        let mut code = 0;
        let length = i32::try_from(values.len()).unwrap_or(i32::MAX);
        // SAFETY: a live inlet, a buffer of `length` doubles and a place for the code.
        let stamp = unsafe {
            (self.library.functions.pull_sample_d)(
                self.handle,
                values.as_mut_ptr(),
                length,
                timeout_s,
                &raw mut code,
            )
        };
        check(code)?;
        Ok((stamp != 0.0).then_some((stamp, values)))
    }

    /// How far the outlet's clock is behind ours, as liblsl measures it.
    pub fn time_correction(&self, timeout_s: f64) -> Result<f64, String> {
        let mut code = 0;
        // SAFETY: a live inlet and a place for the error code.
        let offset = unsafe {
            (self.library.functions.time_correction)(self.handle, timeout_s, &raw mut code)
        };
        check(code)?;
        Ok(offset)
    }
}

impl Drop for Inlet {
    fn drop(&mut self) {
        // SAFETY: made by lsl_create_inlet, destroyed once.
        unsafe { (self.library.functions.destroy_inlet)(self.handle) }
    }
}
