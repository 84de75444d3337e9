#![no_main]
// `init` exits before libFuzzer starts, on purpose: what the macro puts after it never runs.
#![allow(unreachable_code)]
//! Not a fuzz target: writes the seed corpora ([`fruitcloud_fuzz::seeds`]) to
//! `$FRUITCLOUD_SEED_DIR/<target>/` and exits before libFuzzer starts. It is built as one of the
//! fuzz binaries so that it shares their (instrumented) build instead of compiling every crate
//! a second time; `scripts/fuzz-smoke.sh` runs it.
libfuzzer_sys::fuzz_target!(
    init: {
        let dir = std::env::var_os("FRUITCLOUD_SEED_DIR")
            .expect("set FRUITCLOUD_SEED_DIR to the corpus directory");
        match fruitcloud_fuzz::seeds::write_all(std::path::Path::new(&dir)) {
            Ok(n) => {
                eprintln!("wrote {n} seeds under {}", std::path::Path::new(&dir).display());
                std::process::exit(0);
            }
            Err(e) => {
                eprintln!("writing seeds: {e}");
                std::process::exit(1);
            }
        }
    },
    |_data: &[u8]| {}
);
