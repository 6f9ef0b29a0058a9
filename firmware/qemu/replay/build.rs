//! Puts memory.x where cortex-m-rt's link.x finds it, and the replay's data (the file named by
//! `TWIP_REPLAY_DATA`, written by replay.sh) where `main.rs` includes it.
use std::path::PathBuf;

fn main() {
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("OUT_DIR"));
    std::fs::copy("memory.x", out.join("memory.x")).expect("memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-env-changed=TWIP_REPLAY_DATA");
    let data = std::env::var_os("TWIP_REPLAY_DATA")
        .expect("TWIP_REPLAY_DATA names the replay's data file: run firmware/qemu/replay.sh");
    println!("cargo:rerun-if-changed={}", PathBuf::from(&data).display());
    std::fs::copy(&data, out.join("replay_data.rs")).expect("the replay's data file");
}
