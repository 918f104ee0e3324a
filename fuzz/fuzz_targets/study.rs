//! The path a study takes into a server, for long fuzzing runs: the input
//! is tried as protobuf (`v1::Study`) and as TOML text, and whatever parses
//! goes through the conversion (proto/src/convert/) and `rmuq::validate`.
//! A panic is a bug; so is a refusal that names no field. The same
//! properties run briefly in `cargo test` (proto/tests/properties.rs).

#![no_main]

use libfuzzer_sys::fuzz_target;
use prost::Message;
use rmuq::{Limits, Study};
use rmuq_proto::v1;

const SECTIONS: [&str; 9] = ["name", "samples", "seed", "window_steps", "shard_samples", "mechanism", "task", "uncertainty", "study"];

fn check(study: &Study) {
    let limits = Limits { max_samples: 10_000, max_steps: 100_000, max_shards: 1_000 };
    if let Err(invalid) = rmuq::validate(study, &limits) {
        assert!(!invalid.0.is_empty());
        for e in &invalid.0 {
            let section = e.field.split(['.', '[']).next().unwrap_or("");
            assert!(SECTIONS.contains(&section), "refusal without a study field: {e:?}");
        }
    }
}

fuzz_target!(|data: &[u8]| {
    if let Ok(pb) = v1::Study::decode(data) {
        let study = Study::from(pb);
        check(&study);
        let _ = v1::Study::from(&study).encode_to_vec();
    }
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(study) = Study::from_toml(text)
    {
        check(&study);
    }
});
