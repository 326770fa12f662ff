//! The pointer helpers of both C boundaries (`fmi2::exports`, `fmi3::exports`): strings and
//! arrays from the importer's pointers, checked for NULL, and a panic's message.

use libc::{c_char, size_t};
use std::ffi::CStr;

/// # Safety
/// `p` is NULL or a NUL-terminated string that outlives `'a`.
pub unsafe fn text<'a>(p: *const c_char) -> Option<&'a str> {
    if p.is_null() {
        None
    } else {
        // SAFETY: a non-NULL fmi2String / fmi3String is a NUL-terminated string.
        unsafe { CStr::from_ptr(p) }.to_str().ok()
    }
}

/// A slice from (pointer, length): NULL is allowed only with length zero.
///
/// # Safety
/// A non-NULL `p` points to `n` valid elements that outlive `'a`.
pub unsafe fn slice<'a, T>(p: *const T, n: size_t) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: the importer passes arrays of at least n elements.
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// # Safety
/// As for `slice`, and nothing else refers to the elements while `'a` lasts.
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: size_t) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: as for `slice`, and the array is the importer's to be written.
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

/// What a caught panic says.
pub fn panic_text(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}
