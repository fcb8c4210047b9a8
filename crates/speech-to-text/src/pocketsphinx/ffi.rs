//! The only `unsafe` code of the workspace: hand-written bindings to Debian's pocketsphinx
//! 0.8+5prealpha (`pocketsphinx.h`, `cmd_ln.h`) and the safe [`Decoder`] wrapped around them.
//!
//! `unsafe` is allowed here, and only here, because calling C is unsafe by definition. The wrapper
//! keeps the invariants the C API needs: the decoder pointer is non-null and owned by exactly one
//! `Decoder`, freed once in `Drop`; the argument strings outlive the configuration that may point
//! at them; a `Decoder` is used by one thread at a time (`&mut self`), since pocketsphinx decoders
//! are not thread-safe; and the hypothesis string is copied before the next call can free it.
#![allow(unsafe_code)]

use std::ffi::{CStr, CString, c_char, c_int};

/// `cmd_ln_t`: opaque.
#[repr(C)]
struct CmdLn {
    _private: [u8; 0],
}
/// `arg_t`: opaque, only passed back to the library.
#[repr(C)]
struct Arg {
    _private: [u8; 0],
}
/// `ps_decoder_t`: opaque.
#[repr(C)]
struct PsDecoder {
    _private: [u8; 0],
}

#[link(name = "pocketsphinx")]
#[link(name = "sphinxbase")]
unsafe extern "C" {
    fn ps_args() -> *const Arg;
    fn cmd_ln_parse_r(
        inout_cmdln: *mut CmdLn,
        defn: *const Arg,
        argc: i32,
        argv: *mut *mut c_char,
        strict: i32,
    ) -> *mut CmdLn;
    fn cmd_ln_free_r(cmdln: *mut CmdLn) -> c_int;
    fn ps_init(config: *mut CmdLn) -> *mut PsDecoder;
    fn ps_free(ps: *mut PsDecoder) -> c_int;
    fn ps_start_utt(ps: *mut PsDecoder) -> c_int;
    fn ps_process_raw(
        ps: *mut PsDecoder,
        data: *const i16,
        n_samples: usize,
        no_search: c_int,
        full_utt: c_int,
    ) -> c_int;
    fn ps_end_utt(ps: *mut PsDecoder) -> c_int;
    fn ps_get_hyp(ps: *mut PsDecoder, out_best_score: *mut i32) -> *const c_char;
}

/// One pocketsphinx decoder with its configuration.
pub(crate) struct Decoder {
    ps: *mut PsDecoder,
    config: *mut CmdLn,
    /// `cmd_ln_parse_r` keeps pointers to the argument names as hash keys, so the strings must live
    /// as long as the configuration.
    _args: Vec<CString>,
}

// SAFETY: the decoder has no thread affinity; it only must not be used by two threads at once,
// which `&mut self` on every method guarantees.
unsafe impl Send for Decoder {}

impl Decoder {
    /// Builds a decoder from command-line style options (`["-hmm", dir, "-lm", file, ...]`).
    pub(crate) fn new(options: &[(&str, &str)]) -> Result<Self, String> {
        // argv[0] is the program name: cmd_ln_parse_r starts at argv[1].
        let mut args = vec![CString::new("cair-stt").map_err(|e| e.to_string())?];
        for (name, value) in options {
            args.push(CString::new(*name).map_err(|_| format!("NUL byte in option {name:?}"))?);
            args.push(CString::new(*value).map_err(|_| format!("NUL byte in value of {name}"))?);
        }
        let mut argv: Vec<*mut c_char> = args.iter().map(|a| a.as_ptr().cast_mut()).collect();
        let argc = i32::try_from(argv.len()).map_err(|_| "too many options".to_owned())?;
        // SAFETY: argv holds argc valid NUL-terminated strings that outlive the call and the
        // configuration (kept in `_args`); the library does not write through them.
        let config =
            unsafe { cmd_ln_parse_r(std::ptr::null_mut(), ps_args(), argc, argv.as_mut_ptr(), 1) };
        if config.is_null() {
            return Err("pocketsphinx rejected its options".into());
        }
        // SAFETY: config is a valid configuration; ps_init takes its own reference to it.
        let ps = unsafe { ps_init(config) };
        if ps.is_null() {
            // SAFETY: config is valid and no longer used.
            unsafe { cmd_ln_free_r(config) };
            return Err(
                "pocketsphinx could not load its model (see its log for which file)".into(),
            );
        }
        Ok(Self {
            ps,
            config,
            _args: args,
        })
    }

    /// Decodes one utterance of 16 kHz mono 16-bit samples; returns the raw hypothesis ("" when
    /// nothing was recognised).
    pub(crate) fn decode(&mut self, samples: &[i16]) -> Result<String, String> {
        // SAFETY: self.ps is a valid decoder used by this thread alone; `samples` is a valid slice
        // of `samples.len()` values that outlives the call.
        unsafe {
            if ps_start_utt(self.ps) < 0 {
                return Err("ps_start_utt failed".into());
            }
            // full_utt = 1: the whole utterance at once, so cepstral mean normalisation uses all of it.
            let frames = ps_process_raw(self.ps, samples.as_ptr(), samples.len(), 0, 1);
            let ended = ps_end_utt(self.ps);
            if frames < 0 {
                return Err("ps_process_raw failed".into());
            }
            if ended < 0 {
                return Err("ps_end_utt failed".into());
            }
            let mut score = 0i32;
            let hyp = ps_get_hyp(self.ps, &mut score);
            if hyp.is_null() {
                return Ok(String::new());
            }
            // Copied now: the decoder owns the string and frees it on the next utterance.
            Ok(CStr::from_ptr(hyp).to_string_lossy().into_owned())
        }
    }
}

impl Drop for Decoder {
    fn drop(&mut self) {
        // SAFETY: both pointers are valid and owned by this value; the decoder is freed first
        // because it holds a reference to the configuration.
        unsafe {
            ps_free(self.ps);
            cmd_ln_free_r(self.config);
        }
    }
}
