//! Seeded fuzzing of the two decoders that take outside input: `proto::decode` (every payload
//! off the network) and `scenario::Mission::from_toml` (every config a user writes).
//!
//! Inputs are valid messages and the repository's configs, structurally mutated (bit flips,
//! boundary bytes, inserted, deleted and repeated ranges, truncation; for TOML: lines deleted,
//! repeated and swapped, values replaced by extremes and by other types, keys renamed, bytes
//! inserted), plus plain random bytes. The property: no input panics; a decoded message encodes
//! and decodes to the same bytes and passes the gate without panicking; every config error names
//! the file. A short pass runs with the tests; the long pass (10 million messages and a million
//! configs by default; `FUZZ_INPUTS`, `FUZZ_CONFIGS` and `FUZZ_SEED` change them) is
//! `cargo test --release --test fuzz -- --ignored --nocapture`.

use std::panic::{AssertUnwindSafe, catch_unwind};

#[path = "../crates/proto/tests/samples/mod.rs"]
mod samples;

use proto::{Channel, Envelope, Gate, PROTOCOL_VERSION, decode, encode};
use scenario::Mission;

/// SplitMix64: a seeded stream of numbers, enough to pick mutations reproducibly.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in 0..n (n > 0).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// What a pass found.
#[derive(Debug, Default)]
struct Tally {
    inputs: u64,
    accepted: u64,
    rejected: u64,
    panics: u64,
}

/// One valid message of every kind, as its sender would seal it.
fn envelopes() -> Vec<Envelope> {
    samples::samples().into_iter().map(samples::sealed).collect()
}

/// One structural mutation of `input`.
fn mutate(rng: &mut Rng, input: &[u8]) -> Vec<u8> {
    let mut b = input.to_vec();
    let rounds = 1 + rng.below(4);
    for _ in 0..rounds {
        let n = b.len();
        match rng.below(8) {
            0 if n > 0 => {
                let i = rng.below(n);
                b[i] ^= 1 << rng.below(8);
            }
            1 if n > 0 => {
                let i = rng.below(n);
                b[i] = [0x00, 0xff, 0x7f, 0x80, 0x01][rng.below(5)];
            }
            2 => {
                let i = rng.below(n + 1);
                let k = 1 + rng.below(16);
                let fill: Vec<u8> = (0..k).map(|_| rng.next() as u8).collect();
                b.splice(i..i, fill);
            }
            3 if n > 0 => {
                let i = rng.below(n);
                let k = 1 + rng.below((n - i).min(32));
                b.drain(i..i + k);
            }
            4 if n > 0 => {
                let i = rng.below(n);
                let k = 1 + rng.below((n - i).min(64));
                let copy = b[i..i + k].to_vec();
                let at = rng.below(b.len() + 1);
                b.splice(at..at, copy);
            }
            5 => b.truncate(rng.below(n + 1)),
            // A varint that claims a huge length or count.
            6 => {
                let i = rng.below(n + 1);
                b.splice(i..i, [0xff, 0xff, 0xff, 0xff, 0x0f]);
            }
            _ => {
                // Random bytes behind a valid version.
                let k = rng.below(200);
                b = PROTOCOL_VERSION.to_le_bytes().to_vec();
                b.extend((0..k).map(|_| rng.next() as u8));
            }
        }
    }
    b
}

fn fuzz_decode(seed: u64, inputs: u64) -> Tally {
    let samples: Vec<Vec<u8>> = envelopes().iter().map(encode).collect();
    let mut rng = Rng(seed);
    let mut tally = Tally::default();
    let mut gate = Gate::new("urban-7");
    let channels = [Channel::Sense, Channel::Done, Channel::Control, Channel::Plan];
    for _ in 0..inputs {
        let pick = rng.below(samples.len());
        let input = mutate(&mut rng, &samples[pick]);
        let (channel, key) = (channels[rng.below(channels.len())], Some(rng.below(6) as u32));
        tally.inputs += 1;
        let ok = catch_unwind(AssertUnwindSafe(|| match decode(&input) {
            Ok(envelope) => {
                let again = encode(&envelope);
                let back = decode(&again).expect("a decoded message decodes again");
                assert_eq!(encode(&back), again, "encoding is stable");
                let _ = gate.admit(channel, key, &envelope, 10.0);
                true
            }
            Err(_) => false,
        }));
        match ok {
            Ok(true) => tally.accepted += 1,
            Ok(false) => tally.rejected += 1,
            Err(_) => tally.panics += 1,
        }
    }
    tally
}

fn configs() -> Vec<(String, String)> {
    let root = env!("CARGO_MANIFEST_DIR");
    let mut out = Vec::new();
    for dir in ["configs", "configs/stress"] {
        let mut names: Vec<_> = std::fs::read_dir(format!("{root}/{dir}"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        names.sort();
        for p in names {
            out.push((p.display().to_string(), std::fs::read_to_string(&p).unwrap()));
        }
    }
    out
}

const EXTREMES: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e308",
    "-1e308",
    "1e-320",
    "99999999999999999999",
    "18446744073709551615",
    "\"x\"",
    "[]",
    "{}",
    "[1, 2]",
    "true",
    "\"\"",
    "[[]]",
    "{ a = 1 }",
    "-0.0",
];

/// One structural mutation of a TOML text.
fn mutate_toml(rng: &mut Rng, text: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let rounds = 1 + rng.below(3);
    for _ in 0..rounds {
        let n = lines.len().max(1);
        let i = rng.below(n).min(lines.len().saturating_sub(1));
        match rng.below(8) {
            0 if !lines.is_empty() => {
                lines.remove(i);
            }
            1 if !lines.is_empty() => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            2 if lines.len() > 1 => {
                let j = rng.below(lines.len());
                lines.swap(i, j);
            }
            3 | 4 if !lines.is_empty() => {
                // A value replaced by an extreme or by another type.
                if let Some(eq) = lines[i].find('=') {
                    let v = EXTREMES[rng.below(EXTREMES.len())];
                    lines[i] = format!("{} = {v}", &lines[i][..eq].trim_end());
                }
            }
            5 if !lines.is_empty() => {
                // A key renamed to another key of the file.
                let j = rng.below(lines.len());
                if let (Some(a), Some(b)) = (lines[i].find('='), lines[j].find('=')) {
                    let key = lines[j][..b].trim().to_string();
                    lines[i] = format!("{key} {}", &lines[i][a..]);
                }
            }
            6 if !lines.is_empty() => {
                let junk = ["\u{0}", "\u{feff}", "é", "[", "]]", "\"", "'''", "#", "\\", "\u{7f}", "= ="];
                let at = rng.below(lines[i].len() + 1);
                if lines[i].is_char_boundary(at) {
                    lines[i].insert_str(at, junk[rng.below(junk.len())]);
                }
            }
            _ => {
                let keep = rng.below(lines.len() + 1);
                lines.truncate(keep);
            }
        }
    }
    lines.join("\n")
}

fn fuzz_configs(seed: u64, inputs: u64) -> Tally {
    let samples = configs();
    let mut rng = Rng(seed);
    let mut tally = Tally::default();
    for _ in 0..inputs {
        let pick = rng.below(samples.len());
        let input = mutate_toml(&mut rng, &samples[pick].1);
        tally.inputs += 1;
        match catch_unwind(AssertUnwindSafe(|| Mission::from_toml("fuzz.toml", &input))) {
            Ok(Ok(_)) => tally.accepted += 1,
            Ok(Err(e)) => {
                assert!(e.to_string().contains("fuzz.toml"), "an error that does not name the file: {e}\n{input}");
                tally.rejected += 1;
            }
            Err(_) => {
                eprintln!("panic on:\n{input}");
                tally.panics += 1;
            }
        }
    }
    tally
}

#[test]
fn a_short_pass_finds_no_panic() {
    let d = fuzz_decode(1, 20_000);
    let c = fuzz_configs(1, 2_000);
    println!("decode: {d:?}\nconfigs: {c:?}");
    assert_eq!((d.panics, c.panics), (0, 0), "decode {d:?}, configs {c:?}");
    // The mutations reach both sides of each decoder.
    assert!(d.accepted > 0 && d.rejected > 0, "{d:?}");
    assert!(c.accepted > 0 && c.rejected > 0, "{c:?}");
}

#[test]
#[ignore]
fn the_long_pass() {
    let n: u64 = std::env::var("FUZZ_INPUTS").ok().and_then(|s| s.parse().ok()).unwrap_or(10_000_000);
    let seed: u64 = std::env::var("FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(1);
    let t0 = std::time::Instant::now();
    let d = fuzz_decode(seed, n);
    let td = t0.elapsed();
    let m: u64 = std::env::var("FUZZ_CONFIGS").ok().and_then(|s| s.parse().ok()).unwrap_or(n / 10);
    let c = fuzz_configs(seed, m);
    println!("seed {seed}: decode {d:?} in {td:.1?}; configs {c:?} in {:.1?}", t0.elapsed() - td);
    assert_eq!((d.panics, c.panics), (0, 0));
}
