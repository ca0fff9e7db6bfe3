//! Build script: links avr-libc's assembly float routines: its math functions under `cdpr_avr_*` names
//! (always: cdpr-core in f32 calls them on AVR), and with feature `avr-libc-float` (default) its f32
//! soft-float arithmetic ahead of compiler_builtins' Rust routines; and always avr-libc's `memcpy`,
//! `memset` and `memmove`.
//!
//! compiler_builtins' Rust `memcpy` moves a byte in about 20 cycles on the AVR, avr-libc's assembly in
//! 7; by-value results in the control cycle made it a quarter of the cycle's time (simavr profile,
//! `scripts/avr-profile.py`). Its `memcpy`/`memset` are weak, so a strong definition linked ahead of
//! it wins, as the float routines do below.
//!
//! compiler_builtins defines `__addsf3`, `__mulsf3`, `sqrtf`... as weak symbols, and the linker
//! takes each from the first archive that defines it; compiler_builtins comes last on rustc's link
//! line, so a library this crate links comes first and wins. But avr-libc's libm.a cannot be linked
//! whole: its C-named functions are single precision under their double names (`sqrt`, `floor`,
//! `fmax`, `sin`...), and an f64 operation lowered to such a libcall would silently bind to them.
//! So this makes a copy of libm.a in which only the `__*` soft-float routines (all single
//! precision) and `sqrtf` stay global; every other symbol becomes local and invisible to the link.
//!
//! Without the feature, the standard soft-float libcalls (`__addsf3`, `__mulsf3`, `__fixunssfsi`...)
//! are made local too, so that the Rust code's f32 arithmetic, and the avr-libc math functions'
//! own calls to those libcalls, bind to compiler_builtins. avr-libc's internal helpers (`__fp_*`,
//! the `__*sf3x` unrounded entry points, `__*sf3_pse`) must stay global in both cases: its math
//! functions call them across archive members, compiler_builtins has no such symbols, and made
//! local they are left undefined and the link fails.
use std::env;
use std::path::{Path, PathBuf};
use std::process::Command;

/// avr-libc's single-precision math functions (its `double` is a float) the core calls, renamed so that
/// no f64 libcall can bind to them.
const MATH: [&str; 9] = ["sqrt", "sin", "cos", "atan", "atan2", "round", "ceil", "cbrt", "acos"];
/// avr-libc's memory routines, linked ahead of compiler_builtins' weak ones.
const MEMORY: [&str; 3] = ["memcpy", "memset", "memmove"];
/// libm.a's own helpers that those call across its objects (`avr-nm`: undefined in one member,
/// defined in another), renamed the same way so the calls still resolve.
const HELPERS: [&str; 6] = ["exp", "inverse", "ldexp", "log", "modf", "square"];
/// avr-libc's internal float helpers, called across libm.a's members with its own conventions and
/// under names compiler_builtins does not define: kept global with or without the feature (the
/// remaining cross-member `__*` references are the standard libcalls). `avr-nm -A libm.a` lists them.
const INTERNAL: [&str; 3] = ["__fp_*", "__*sf3x", "__*sf3_pse"];

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if env::var("CARGO_CFG_TARGET_ARCH").as_deref() != Ok("avr") {
        return;
    }
    let soft_float = env::var_os("CARGO_FEATURE_AVR_LIBC_FLOAT").is_some();
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("OUT_DIR"));
    let libm = avr_libc_archive("libm.a");
    let filtered = out.join("libcdpr_avrlibc_sf.a");
    let mut objcopy = Command::new("avr-objcopy");
    objcopy.arg("--wildcard");
    for f in MATH.iter().chain(&HELPERS) {
        objcopy.arg(format!("--redefine-sym={f}=cdpr_avr_{f}"));
    }
    objcopy.arg("--keep-global-symbol=cdpr_avr_*");
    for pattern in INTERNAL {
        objcopy.arg(format!("--keep-global-symbol={pattern}"));
    }
    if soft_float {
        objcopy.arg("--keep-global-symbol=__*");
        // f32 `sqrt` (core::f32::math::sqrt, libm's sqrtf) lowers to a call to `sqrtf`; avr-libc
        // defines it in sqrt.o next to `sqrt` (renamed above, so the alias is not)
        objcopy.arg("--keep-global-symbol=sqrtf");
    }
    run_objcopy(objcopy, &libm, &filtered);
    println!("cargo:rustc-link-search=native={}", out.display());
    // -bundle: passed as `-l` to the final link (in this crate's place, before compiler_builtins)
    // rather than copied into the rlib
    println!("cargo:rustc-link-lib=static:-bundle=cdpr_avrlibc_sf");

    // avr-libc's memory routines: a copy of libc.a in which only they stay global, so that nothing
    // else of the C library can bind to the Rust code's calls.
    let libc = avr_libc_archive("libc.a");
    let filtered = out.join("libcdpr_avrlibc_mem.a");
    let mut objcopy = Command::new("avr-objcopy");
    for f in MEMORY {
        objcopy.arg(format!("--keep-global-symbol={f}"));
    }
    run_objcopy(objcopy, &libc, &filtered);
    println!("cargo:rustc-link-lib=static:-bundle=cdpr_avrlibc_mem");
}

/// The path of one of avr-libc's archives for the ATmega2560 (`libm.a`, `libc.a`), as avr-gcc finds it.
fn avr_libc_archive(name: &str) -> PathBuf {
    let found = Command::new("avr-gcc")
        .args(["-mmcu=atmega2560", &format!("-print-file-name={name}")])
        .output()
        .expect("cannot run avr-gcc (apt-get install gcc-avr avr-libc)");
    let path = PathBuf::from(String::from_utf8_lossy(&found.stdout).trim());
    if !path.is_absolute() || !path.exists() {
        panic!("avr-gcc found no {name} for atmega2560 (apt-get install avr-libc)");
    }
    println!("cargo:rerun-if-changed={}", path.display());
    path
}

/// Runs `objcopy` (its symbol options given) from `input` to `output`.
fn run_objcopy(mut objcopy: Command, input: &Path, output: &Path) {
    let status =
        objcopy.arg(input).arg(output).status().expect("cannot run avr-objcopy (apt-get install binutils-avr)");
    assert!(status.success(), "avr-objcopy failed on {}", input.display());
}
