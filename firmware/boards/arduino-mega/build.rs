//! Build script: links avr-libc's assembly float routines: its math functions under `cdpr_avr_*` names
//! (always: cdpr-core in f32 calls them on AVR), and with feature `avr-libc-float` (default) its f32
//! soft-float arithmetic ahead of compiler_builtins' Rust routines.
//!
//! compiler_builtins defines `__addsf3`, `__mulsf3`, `sqrtf`... as weak symbols, and the linker
//! takes each from the first archive that defines it; compiler_builtins comes last on rustc's link
//! line, so a library this crate links comes first and wins. But avr-libc's libm.a cannot be linked
//! whole: its C-named functions are single precision under their double names (`sqrt`, `floor`,
//! `fmax`, `sin`...), and an f64 operation lowered to such a libcall would silently bind to them.
//! So this makes a copy of libm.a in which only the `__*` soft-float routines (all single
//! precision) and `sqrtf` stay global; every other symbol becomes local and invisible to the link.
use std::env;
use std::path::PathBuf;
use std::process::Command;

/// avr-libc's single-precision math functions (its `double` is a float) the core calls, renamed so that
/// no f64 libcall can bind to them.
const MATH: [&str; 9] = ["sqrt", "sin", "cos", "atan", "atan2", "round", "ceil", "cbrt", "acos"];
/// libm.a's own helpers that those call across its objects (`avr-nm`: undefined in one member,
/// defined in another), renamed the same way so the calls still resolve.
const HELPERS: [&str; 6] = ["exp", "inverse", "ldexp", "log", "modf", "square"];

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if env::var("CARGO_CFG_TARGET_ARCH").as_deref() != Ok("avr") {
        return;
    }
    let soft_float = env::var_os("CARGO_FEATURE_AVR_LIBC_FLOAT").is_some();
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("OUT_DIR"));
    let found = Command::new("avr-gcc")
        .args(["-mmcu=atmega2560", "-print-file-name=libm.a"])
        .output()
        .expect("feature avr-libc-float: cannot run avr-gcc (apt-get install gcc-avr avr-libc)");
    let libm = PathBuf::from(String::from_utf8_lossy(&found.stdout).trim());
    if !libm.is_absolute() || !libm.exists() {
        panic!("feature avr-libc-float: avr-gcc found no libm.a for atmega2560 (apt-get install avr-libc)");
    }
    println!("cargo:rerun-if-changed={}", libm.display());
    let filtered = out.join("libcdpr_avrlibc_sf.a");
    let mut objcopy = Command::new("avr-objcopy");
    objcopy.arg("--wildcard");
    for f in MATH.iter().chain(&HELPERS) {
        objcopy.arg(format!("--redefine-sym={f}=cdpr_avr_{f}"));
    }
    objcopy.arg("--keep-global-symbol=cdpr_avr_*");
    if soft_float {
        objcopy.arg("--keep-global-symbol=__*");
    }
    let status = objcopy
        .arg(&libm)
        .arg(&filtered)
        .status()
        .expect("feature avr-libc-float: cannot run avr-objcopy (apt-get install binutils-avr)");
    assert!(status.success(), "avr-objcopy failed on {}", libm.display());
    println!("cargo:rustc-link-search=native={}", out.display());
    // -bundle: passed as `-l` to the final link (in this crate's place, before compiler_builtins)
    // rather than copied into the rlib
    println!("cargo:rustc-link-lib=static:-bundle=cdpr_avrlibc_sf");
}
