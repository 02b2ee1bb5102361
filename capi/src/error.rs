//! Status codes, the typed errors behind them, the per-handle message buffer, and the guard
//! every entry point runs its body in (no panic crosses the boundary).

use std::ffi::{c_char, CStr};
use std::fmt::{self, Write};
use std::panic::{catch_unwind, AssertUnwindSafe};

use iivs::control::{ControlError, ControllerError};
use iivs::sim::ScenarioError;
use iivs::task::TaskError;
use iivs::ModelError;

/// What a call returned: `IIVS_STATUS_OK` (0), or why it failed (the handle's `*_last_error`
/// or the constructor's message buffer says more).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IivsStatus {
    /// Success.
    Ok = 0,
    /// A pointer argument was NULL.
    NullPointer = 1,
    /// An array's length is not the one required (two active joints).
    WrongLength = 2,
    /// A number was NaN or infinite.
    NotFinite = 3,
    /// A string was not UTF-8.
    BadString = 4,
    /// An argument outside its range (an enum value, a gain, a period).
    InvalidArgument = 5,
    /// The URDF could not be read or parsed, or a model operation failed.
    Model = 6,
    /// The planar task could not be built or evaluated (joints, plane, singular J).
    Task = 7,
    /// The scenario TOML was refused.
    Scenario = 8,
    /// The controller refused the call (not reset, time reversed, a frame from the future...).
    Controller = 9,
    /// A panic inside iivs was caught at the boundary (a bug: please report the message).
    Panic = 10,
}

/// Why a call failed: each variant maps to one [`IivsStatus`].
#[derive(Debug, thiserror::Error)]
pub enum CapiError {
    #[error("{0} is a null pointer")]
    Null(&'static str),
    #[error("{what} has {got} entries; {want} are needed (the task's two active joints)")]
    Length {
        what: &'static str,
        got: usize,
        want: usize,
    },
    #[error("{what}[{index}] is {value}, not a finite number")]
    NotFinite {
        what: &'static str,
        index: usize,
        value: f64,
    },
    #[error("{0} is not UTF-8 text")]
    BadString(&'static str),
    #[error("{what} = {value}: {why}")]
    Invalid {
        what: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Task(#[from] TaskError),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error(transparent)]
    Controller(#[from] ControllerError),
    #[error(transparent)]
    Control(#[from] ControlError),
    #[error("the scenario's controller reads servo.image_velocity = \"sensor\", a simulator's perfect image-velocity sensor, which a loop calling update does not have: set \"model\" (K-hat_p J qdot) or \"frames\"")]
    NeedsSensor,
    #[error("panic inside iivs (a bug, caught at the C boundary): {0}")]
    Panic(String),
}

impl CapiError {
    /// The status code of this error.
    pub fn status(&self) -> IivsStatus {
        match self {
            CapiError::Null(_) => IivsStatus::NullPointer,
            CapiError::Length { .. } => IivsStatus::WrongLength,
            CapiError::NotFinite { .. } => IivsStatus::NotFinite,
            CapiError::BadString(_) => IivsStatus::BadString,
            CapiError::Invalid { .. } | CapiError::Control(_) => IivsStatus::InvalidArgument,
            CapiError::Model(_) => IivsStatus::Model,
            CapiError::Task(_) => IivsStatus::Task,
            CapiError::Scenario(_) | CapiError::NeedsSensor => IivsStatus::Scenario,
            CapiError::Controller(ControllerError::Config(_)) => IivsStatus::InvalidArgument,
            CapiError::Controller(ControllerError::NonFinite(_)) => IivsStatus::NotFinite,
            CapiError::Controller(_) => IivsStatus::Controller,
            CapiError::Panic(_) => IivsStatus::Panic,
        }
    }
}

/// Bytes a handle keeps for its last message (longer messages are cut at a character).
pub const IIVS_MESSAGE_CAPACITY: usize = 1024;

/// A NUL-terminated message in a fixed buffer: setting it never allocates.
pub struct Message {
    buf: [u8; IIVS_MESSAGE_CAPACITY],
    len: usize,
}

impl Default for Message {
    fn default() -> Self {
        Self {
            buf: [0; IIVS_MESSAGE_CAPACITY],
            len: 0,
        }
    }
}

impl Message {
    /// Replaces the message by `e`'s text.
    pub fn set(&mut self, e: &dyn fmt::Display) {
        self.len = 0;
        let mut w = Truncating {
            buf: &mut self.buf,
            len: 0,
        };
        let _ = write!(w, "{e}");
        self.len = w.len;
        self.buf[self.len] = 0;
    }

    /// Empties the message.
    pub fn clear(&mut self) {
        self.len = 0;
        self.buf[0] = 0;
    }

    /// The message as a C string (valid while the buffer is not changed).
    pub fn as_ptr(&self) -> *const c_char {
        self.buf.as_ptr().cast()
    }

    /// The message's text.
    pub fn as_str(&self) -> &str {
        std::str::from_utf8(&self.buf[..self.len]).unwrap_or("")
    }
}

/// Writes into a byte buffer, keeping the last byte for the NUL and cutting at a character.
struct Truncating<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl Write for Truncating<'_> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let room = self.buf.len().saturating_sub(1 + self.len);
        let mut take = s.len().min(room);
        while !s.is_char_boundary(take) {
            take -= 1;
        }
        self.buf[self.len..self.len + take].copy_from_slice(&s.as_bytes()[..take]);
        self.len += take;
        Ok(())
    }
}

/// Writes `e`'s text, NUL-terminated and cut to fit, into a caller's buffer of `len` bytes
/// (nothing when `buf` is NULL or `len` is 0).
///
/// # Safety
/// `buf` is NULL or points to `len` writable bytes.
pub unsafe fn write_to_buffer(e: &dyn fmt::Display, buf: *mut c_char, len: usize) {
    if buf.is_null() || len == 0 {
        return;
    }
    // SAFETY: the caller's contract.
    let bytes = unsafe { std::slice::from_raw_parts_mut(buf.cast::<u8>(), len) };
    let mut w = Truncating { buf: bytes, len: 0 };
    let _ = write!(w, "{e}");
    let end = w.len;
    bytes[end] = 0;
}

/// Runs `f`, catching a panic as [`CapiError::Panic`].
pub fn guard<T>(f: impl FnOnce() -> Result<T, CapiError>) -> Result<T, CapiError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic without a message".to_string());
            Err(CapiError::Panic(what))
        }
    }
}

/// Frees a handle made by [`construct`] (NULL is ignored); a panic in a destructor is caught.
///
/// # Safety
/// `p` is NULL or a live handle from [`construct`], not used after this call.
pub unsafe fn free<T>(p: *mut T) {
    if p.is_null() {
        return;
    }
    let _ = guard(|| {
        // SAFETY: the caller's contract: made by Box::into_raw in construct.
        drop(unsafe { Box::from_raw(p) });
        Ok(())
    });
}

/// The status of `r`, its message (if any) in `message`, cleared on success.
pub fn report(r: Result<(), CapiError>, message: &mut Message) -> IivsStatus {
    match r {
        Ok(()) => {
            message.clear();
            IivsStatus::Ok
        }
        Err(e) => {
            message.set(&e);
            e.status()
        }
    }
}

/// A constructor's result: the new handle boxed into `*out`, or the message into the caller's
/// buffer.
///
/// # Safety
/// `out` is NULL or writable; `buf` is NULL or `len` writable bytes.
pub unsafe fn construct<T>(
    f: impl FnOnce() -> Result<T, CapiError>,
    out: *mut *mut T,
    buf: *mut c_char,
    len: usize,
) -> IivsStatus {
    let r = guard(|| {
        if out.is_null() {
            return Err(CapiError::Null("out"));
        }
        f()
    });
    match r {
        Ok(v) => {
            // SAFETY: checked non-null above; the caller's contract makes it writable.
            unsafe { *out = Box::into_raw(Box::new(v)) };
            // SAFETY: the caller's contract.
            unsafe { write_to_buffer(&"", buf, len) };
            IivsStatus::Ok
        }
        Err(e) => {
            if !out.is_null() {
                // SAFETY: as above.
                unsafe { *out = std::ptr::null_mut() };
            }
            // SAFETY: the caller's contract.
            unsafe { write_to_buffer(&e, buf, len) };
            e.status()
        }
    }
}

/// A C string argument as UTF-8 text.
///
/// # Safety
/// `s` is NULL or a NUL-terminated string.
pub unsafe fn text<'a>(s: *const c_char, what: &'static str) -> Result<&'a str, CapiError> {
    if s.is_null() {
        return Err(CapiError::Null(what));
    }
    // SAFETY: the caller's contract.
    let c = unsafe { CStr::from_ptr(s) };
    c.to_str().map_err(|_| CapiError::BadString(what))
}

/// Two finite numbers from a C array of `len` entries.
///
/// # Safety
/// `p` is NULL or points to `len` readable doubles.
pub unsafe fn pair(p: *const f64, len: usize, what: &'static str) -> Result<[f64; 2], CapiError> {
    if p.is_null() {
        return Err(CapiError::Null(what));
    }
    if len != 2 {
        return Err(CapiError::Length {
            what,
            got: len,
            want: 2,
        });
    }
    // SAFETY: the caller's contract, and len == 2.
    let v = unsafe { [*p, *p.add(1)] };
    finite(&v, what)?;
    Ok(v)
}

/// Refuses NaN and infinities, naming the entry.
pub fn finite(v: &[f64], what: &'static str) -> Result<(), CapiError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(CapiError::NotFinite {
            what,
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_the_panic_status_with_its_message() {
        let r: Result<(), CapiError> = guard(|| panic!("boom at {}", 3));
        let e = r.unwrap_err();
        assert_eq!(e.status(), IivsStatus::Panic);
        assert!(e.to_string().ends_with("boom at 3"), "{e}");
    }

    #[test]
    fn a_message_is_cut_at_a_character_and_nul_terminated() {
        let mut m = Message::default();
        let long = "é".repeat(IIVS_MESSAGE_CAPACITY);
        m.set(&long);
        assert!(m.as_str().len() < IIVS_MESSAGE_CAPACITY);
        assert!(m.as_str().len() >= IIVS_MESSAGE_CAPACITY - 3);
        assert!(m.as_str().chars().all(|c| c == 'é'));
        // SAFETY: the buffer is NUL-terminated.
        let c = unsafe { CStr::from_ptr(m.as_ptr()) };
        assert_eq!(c.to_str().unwrap(), m.as_str());
    }

    #[test]
    fn a_caller_buffer_gets_a_cut_message() {
        let mut buf = [1 as c_char; 8];
        // SAFETY: 8 writable bytes.
        unsafe { write_to_buffer(&"0123456789", buf.as_mut_ptr(), buf.len()) };
        // SAFETY: NUL-terminated by write_to_buffer.
        let c = unsafe { CStr::from_ptr(buf.as_ptr()) };
        assert_eq!(c.to_str().unwrap(), "0123456");
    }
}
