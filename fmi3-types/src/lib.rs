//! The C types of `fmi3PlatformTypes.h` and `fmi3FunctionTypes.h` (FMI 3.0), written by hand beside
//! `fmi2-types`: the few the project's FMUs and hosts use.
#![allow(non_camel_case_types, non_snake_case)]

use std::ffi::{c_char, c_void};

pub type fmi3Instance = *mut c_void;
pub type fmi3InstanceEnvironment = *mut c_void;
pub type fmi3FMUState = *mut c_void;
pub type fmi3ValueReference = u32;
pub type fmi3Float32 = f32;
pub type fmi3Float64 = f64;
pub type fmi3Int8 = i8;
pub type fmi3UInt8 = u8;
pub type fmi3Int16 = i16;
pub type fmi3UInt16 = u16;
pub type fmi3Int32 = i32;
pub type fmi3UInt32 = u32;
pub type fmi3Int64 = i64;
pub type fmi3UInt64 = u64;
/// C99 `bool`, one byte: held as `u8` (the same ABI) so that a master's byte other than 0 or 1 is read as
/// "not false" instead of becoming an invalid Rust `bool`.
pub type fmi3Boolean = u8;
pub const FMI3_TRUE: fmi3Boolean = 1;
pub const FMI3_FALSE: fmi3Boolean = 0;
pub type fmi3Char = c_char;
pub type fmi3String = *const fmi3Char;
pub type fmi3Byte = u8;
pub type fmi3Binary = *const fmi3Byte;
pub type fmi3Clock = u8;
pub type size_t = usize;

#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum fmi3Status {
    OK = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

impl fmi3Status {
    pub fn name(self) -> &'static str {
        match self {
            fmi3Status::OK => "fmi3OK",
            fmi3Status::Warning => "fmi3Warning",
            fmi3Status::Discard => "fmi3Discard",
            fmi3Status::Error => "fmi3Error",
            fmi3Status::Fatal => "fmi3Fatal",
        }
    }

    /// The status of this code, if it is one (a C enum from a master may hold anything).
    pub fn from_code(code: i32) -> Option<fmi3Status> {
        [fmi3Status::OK, fmi3Status::Warning, fmi3Status::Discard, fmi3Status::Error, fmi3Status::Fatal]
            .into_iter()
            .find(|s| *s as i32 == code)
    }
}

/// `fmi3DependencyKind`, as plain C int values.
pub type fmi3DependencyKind = i32;
pub const FMI3_INDEPENDENT: fmi3DependencyKind = 0;
pub const FMI3_CONSTANT: fmi3DependencyKind = 1;
pub const FMI3_FIXED: fmi3DependencyKind = 2;
pub const FMI3_TUNABLE: fmi3DependencyKind = 3;
pub const FMI3_DISCRETE: fmi3DependencyKind = 4;
pub const FMI3_DEPENDENT: fmi3DependencyKind = 5;

/// `fmi3IntervalQualifier`, as plain C int values.
pub type fmi3IntervalQualifier = i32;

pub type fmi3LogMessageCallback =
    Option<unsafe extern "C" fn(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String)>;
pub type fmi3ClockUpdateCallback = Option<unsafe extern "C" fn(fmi3InstanceEnvironment)>;
pub type fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        fmi3InstanceEnvironment,
        fmi3Float64,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Float64,
    ),
>;
pub type fmi3LockPreemptionCallback = Option<unsafe extern "C" fn()>;
pub type fmi3UnlockPreemptionCallback = Option<unsafe extern "C" fn()>;
