//! A live amplifier through Lab Streaming Layer. liblsl is loaded at run time (the `lsl` crate does not
//! build here; the pylsl wheel ships a liblsl), so the build never depends on it.

use crate::lsl_meta::{LslMeta, MAX_CHANNELS};
use crate::source::{ReadOutcome, Source, SourceError};
use aibmi_proto::StreamInfo;
use libloading::{Library, Symbol};
use std::ffi::{CStr, CString, c_char, c_double, c_int, c_ulong, c_void};
use std::path::Path;

type StreamInfoPtr = *mut c_void;
type InletPtr = *mut c_void;
type XmlPtr = *mut c_void;

/// Environment variable naming liblsl's path when the config does not.
pub const LIBLSL_ENV: &str = "AIBMI_LIBLSL";

struct Api {
    _lib: Library,
    resolve_byprop: unsafe extern "C" fn(
        *mut StreamInfoPtr,
        u32,
        *const c_char,
        *const c_char,
        i32,
        c_double,
    ) -> i32,
    create_inlet: unsafe extern "C" fn(StreamInfoPtr, i32, i32, i32) -> InletPtr,
    destroy_inlet: unsafe extern "C" fn(InletPtr),
    destroy_streaminfo: unsafe extern "C" fn(StreamInfoPtr),
    get_fullinfo: unsafe extern "C" fn(InletPtr, c_double, *mut i32) -> StreamInfoPtr,
    open_stream: unsafe extern "C" fn(InletPtr, c_double, *mut i32),
    channel_count: unsafe extern "C" fn(StreamInfoPtr) -> i32,
    nominal_srate: unsafe extern "C" fn(StreamInfoPtr) -> c_double,
    get_name: unsafe extern "C" fn(StreamInfoPtr) -> *const c_char,
    get_desc: unsafe extern "C" fn(StreamInfoPtr) -> XmlPtr,
    child: unsafe extern "C" fn(XmlPtr, *const c_char) -> XmlPtr,
    next_sibling_n: unsafe extern "C" fn(XmlPtr, *const c_char) -> XmlPtr,
    child_value_n: unsafe extern "C" fn(XmlPtr, *const c_char) -> *const c_char,
    empty: unsafe extern "C" fn(XmlPtr) -> c_int,
    pull_chunk_f: unsafe extern "C" fn(
        InletPtr,
        *mut f32,
        *mut c_double,
        c_ulong,
        c_ulong,
        c_double,
        *mut i32,
    ) -> c_ulong,
}

macro_rules! sym {
    ($lib:expr, $name:literal) => {{
        let s: Symbol<'_, _> = unsafe { $lib.get(concat!($name, "\0").as_bytes()) }
            .map_err(|e| SourceError::Open(format!("liblsl lacks {}: {e}", $name)))?;
        *s
    }};
}

/// Whether this host has a liblsl to load (`path`, or where [`Api`] looks by default), with every
/// function the inlet calls.
pub fn check_library(path: Option<&Path>) -> Result<(), SourceError> {
    Api::load(path).map(|_| ())
}

impl Api {
    fn load(path: Option<&Path>) -> Result<Api, SourceError> {
        let candidates: Vec<std::ffi::OsString> = match path {
            Some(p) => vec![p.as_os_str().to_owned()],
            None => std::env::var_os(LIBLSL_ENV)
                .into_iter()
                .chain(["liblsl.so.2", "liblsl.so", "liblsl.dylib"].map(Into::into))
                .collect(),
        };
        let mut errors = Vec::new();
        for c in &candidates {
            // SAFETY: loading liblsl runs its initialisers, which have no preconditions.
            match unsafe { Library::new(c) } {
                Ok(lib) => {
                    return Ok(Api {
                        resolve_byprop: sym!(lib, "lsl_resolve_byprop"),
                        create_inlet: sym!(lib, "lsl_create_inlet"),
                        destroy_inlet: sym!(lib, "lsl_destroy_inlet"),
                        destroy_streaminfo: sym!(lib, "lsl_destroy_streaminfo"),
                        get_fullinfo: sym!(lib, "lsl_get_fullinfo"),
                        open_stream: sym!(lib, "lsl_open_stream"),
                        channel_count: sym!(lib, "lsl_get_channel_count"),
                        nominal_srate: sym!(lib, "lsl_get_nominal_srate"),
                        get_name: sym!(lib, "lsl_get_name"),
                        get_desc: sym!(lib, "lsl_get_desc"),
                        child: sym!(lib, "lsl_child"),
                        next_sibling_n: sym!(lib, "lsl_next_sibling_n"),
                        child_value_n: sym!(lib, "lsl_child_value_n"),
                        empty: sym!(lib, "lsl_empty"),
                        pull_chunk_f: sym!(lib, "lsl_pull_chunk_f"),
                        _lib: lib,
                    });
                }
                Err(e) => errors.push(format!("{}: {e}", c.to_string_lossy())),
            }
        }
        Err(SourceError::Open(format!(
            "liblsl not found ({}); install pylsl (`pip install pylsl`) and set {LIBLSL_ENV} to its liblsl.so",
            errors.join("; ")
        )))
    }
}

fn c_str(p: *const c_char) -> String {
    if p.is_null() {
        return String::new();
    }
    // SAFETY: liblsl returns NUL-terminated strings owned by the stream info, valid while it lives.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

/// An LSL inlet on a float32 EEG stream.
pub struct LslSource {
    api: Api,
    inlet: InletPtr,
    info: StreamInfo,
    /// Each channel's factor to the published unit (µV for voltages); `None` when all are 1.
    scales: Option<Vec<f32>>,
    timestamps: Vec<f64>,
}

// SAFETY: an liblsl inlet may be used from any thread as long as calls are not concurrent; LslSource is
// only ever used by one actor at a time (&mut self).
unsafe impl Send for LslSource {}

impl LslSource {
    /// Resolves the stream named `name` (waiting up to `timeout_s`), opens an inlet and reads its channel
    /// labels and units from the stream's `desc/channels` metadata.
    pub fn open(
        name: &str,
        library: Option<&Path>,
        timeout_s: f64,
    ) -> Result<LslSource, SourceError> {
        let api = Api::load(library)?;
        let prop = CString::new("name").map_err(|e| SourceError::Open(e.to_string()))?;
        let value = CString::new(name).map_err(|e| SourceError::Open(e.to_string()))?;
        let mut found: [StreamInfoPtr; 4] = [std::ptr::null_mut(); 4];
        // SAFETY: buffer of 4 stream-info pointers, as declared.
        let n = unsafe {
            (api.resolve_byprop)(
                found.as_mut_ptr(),
                4,
                prop.as_ptr(),
                value.as_ptr(),
                1,
                timeout_s,
            )
        };
        if n <= 0 {
            return Err(SourceError::Open(format!(
                "no LSL stream named {name:?} within {timeout_s} s"
            )));
        }
        // SAFETY: found[0] is a valid stream info; the others are released.
        let inlet = unsafe { (api.create_inlet)(found[0], 360, 0, 1) };
        for info in found.iter().take(n as usize) {
            unsafe { (api.destroy_streaminfo)(*info) };
        }
        if inlet.is_null() {
            return Err(SourceError::Open("liblsl could not create an inlet".into()));
        }
        let mut ec = 0i32;
        // SAFETY: inlet is valid; ec receives the error code.
        unsafe { (api.open_stream)(inlet, timeout_s, &mut ec) };
        if ec != 0 {
            unsafe { (api.destroy_inlet)(inlet) };
            return Err(SourceError::Open(format!(
                "cannot open LSL stream {name:?} (error {ec})"
            )));
        }
        let full = unsafe { (api.get_fullinfo)(inlet, timeout_s, &mut ec) };
        if ec != 0 || full.is_null() {
            unsafe { (api.destroy_inlet)(inlet) };
            return Err(SourceError::Open(format!(
                "no full info for LSL stream {name:?} (error {ec})"
            )));
        }
        let meta = unsafe { Self::describe(&api, full) };
        unsafe { (api.destroy_streaminfo)(full) };
        let (info, scales) = match meta.stream_info() {
            Ok(stream) => stream,
            Err(e) => {
                unsafe { (api.destroy_inlet)(inlet) };
                return Err(e);
            }
        };
        let scales = scales.iter().any(|&f| f != 1.0).then_some(scales);
        Ok(LslSource {
            api,
            inlet,
            info,
            scales,
            timestamps: Vec::new(),
        })
    }

    /// Reads name, rate and channel metadata. SAFETY: `full` must be a valid stream info.
    unsafe fn describe(api: &Api, full: StreamInfoPtr) -> LslMeta {
        let channel_count = i64::from(unsafe { (api.channel_count)(full) });
        let rate_hz = unsafe { (api.nominal_srate)(full) };
        let name = c_str(unsafe { (api.get_name)(full) });
        let key = |s: &str| CString::new(s).unwrap_or_default();
        let (k_channels, k_channel, k_label, k_unit) =
            (key("channels"), key("channel"), key("label"), key("unit"));
        let mut channels = Vec::new();
        let most = usize::try_from(channel_count)
            .unwrap_or(0)
            .min(MAX_CHANNELS);
        unsafe {
            let mut ch = (api.child)(
                (api.child)((api.get_desc)(full), k_channels.as_ptr()),
                k_channel.as_ptr(),
            );
            while channels.len() < most && (api.empty)(ch) == 0 {
                channels.push((
                    c_str((api.child_value_n)(ch, k_label.as_ptr())),
                    c_str((api.child_value_n)(ch, k_unit.as_ptr())),
                ));
                ch = (api.next_sibling_n)(ch, k_channel.as_ptr());
            }
        }
        LslMeta {
            name,
            rate_hz,
            channel_count,
            channels,
        }
    }
}

impl Drop for LslSource {
    fn drop(&mut self) {
        // SAFETY: the inlet was created by this library and is destroyed once.
        unsafe { (self.api.destroy_inlet)(self.inlet) };
    }
}

impl Source for LslSource {
    fn info(&self) -> &StreamInfo {
        &self.info
    }

    fn read(&mut self, max_frames: usize, out: &mut Vec<f32>) -> Result<ReadOutcome, SourceError> {
        let c = self.info.channels.len();
        let start = out.len();
        out.resize(start + max_frames * c, 0.0);
        self.timestamps.resize(max_frames, 0.0);
        let mut ec = 0i32;
        // SAFETY: buffers hold max_frames * c floats and max_frames timestamps, as passed.
        let got = unsafe {
            (self.api.pull_chunk_f)(
                self.inlet,
                out[start..].as_mut_ptr(),
                self.timestamps.as_mut_ptr(),
                (max_frames * c) as c_ulong,
                max_frames as c_ulong,
                0.0,
                &mut ec,
            )
        } as usize;
        if ec != 0 {
            out.truncate(start);
            // liblsl's lost-connection error is -2 (lsl_lost_error)
            return if ec == -2 {
                Ok(ReadOutcome::End)
            } else {
                Err(SourceError::Read(format!("liblsl error {ec}")))
            };
        }
        let frames = got / c.max(1);
        out.truncate(start + frames * c);
        if let Some(scales) = &self.scales {
            for frame in out[start..].chunks_exact_mut(c) {
                for (v, f) in frame.iter_mut().zip(scales) {
                    *v *= f;
                }
            }
        }
        Ok(if frames == 0 {
            ReadOutcome::Pending
        } else {
            ReadOutcome::Frames(frames)
        })
    }

    fn is_live(&self) -> bool {
        true
    }
}
