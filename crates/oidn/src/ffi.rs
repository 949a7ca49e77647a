//! The C calls (`oidn::sys`): a CPU device and one `RTLightmap` filter.
#![allow(unsafe_code)]

use super::OidnError;
use oidn::sys;
use std::ffi::CStr;

/// A CPU device, released on drop.
struct Device(sys::OIDNDevice);

impl Device {
    fn cpu() -> Result<Device, OidnError> {
        // SAFETY: creating and committing a device has no preconditions; a null handle is
        // checked before use.
        let d = unsafe { sys::oidnNewDevice(sys::OIDNDeviceType_OIDN_DEVICE_TYPE_CPU) };
        if d.is_null() {
            return Err(OidnError("no CPU device".into()));
        }
        let dev = Device(d);
        unsafe { sys::oidnCommitDevice(dev.0) };
        dev.error()?;
        Ok(dev)
    }

    /// The device's pending error, if any.
    fn error(&self) -> Result<(), OidnError> {
        let mut msg: *const std::os::raw::c_char = std::ptr::null();
        // SAFETY: the handle is live; OIDN writes a pointer to a string it owns (valid until
        // the next call on this device), which is copied at once.
        let code = unsafe { sys::oidnGetDeviceError(self.0, &mut msg) };
        if code == sys::OIDNError_OIDN_ERROR_NONE {
            return Ok(());
        }
        let text = if msg.is_null() {
            format!("error {code}")
        } else {
            unsafe { CStr::from_ptr(msg) }.to_string_lossy().into_owned()
        };
        Err(OidnError(text))
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        // SAFETY: the handle came from oidnNewDevice and is released once.
        unsafe { sys::oidnReleaseDevice(self.0) }
    }
}

/// See [`super::denoise_lightmap`] (and, with `directional`, [`super::denoise_directional`]);
/// the caller checked that `rgb` holds `3 w h` finite floats.
pub(super) fn denoise_lightmap(
    w: usize,
    h: usize,
    rgb: &mut [f32],
    directional: bool,
) -> Result<(), OidnError> {
    let dev = Device::cpu()?;
    // SAFETY: the filter handle is checked and released below; the shared image points at
    // `rgb`, which outlives the filter's execution and has exactly 3 w h floats (checked
    // above); input and output may alias for this filter (OIDN supports in-place filtering).
    unsafe {
        let f = sys::oidnNewFilter(dev.0, c"RTLightmap".as_ptr());
        if f.is_null() {
            dev.error()?;
            return Err(OidnError("this OIDN has no RTLightmap filter".into()));
        }
        let ptr = rgb.as_mut_ptr() as *mut std::os::raw::c_void;
        for name in [c"color", c"output"] {
            sys::oidnSetSharedFilterImage(
                f,
                name.as_ptr(),
                ptr,
                sys::OIDNFormat_OIDN_FORMAT_FLOAT3,
                w,
                h,
                0,
                0,
                0,
            );
        }
        if directional {
            sys::oidnSetFilterBool(f, c"directional".as_ptr(), true);
        }
        sys::oidnCommitFilter(f);
        sys::oidnExecuteFilter(f);
        let r = dev.error();
        sys::oidnReleaseFilter(f);
        r
    }
}
