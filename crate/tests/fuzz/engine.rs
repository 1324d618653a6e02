//! The fuzzing engine of `fuzz.rs`: the capped allocator, the edits that make inputs from the
//! corpus, and the driver that runs a target through proptest for its budget.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestError, TestRng, TestRunner};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

// ---------------------------------------------------------------------------------------------
// The heap cap.

/// The live heap may not pass this: a size field believed before it is checked shows here.
pub(crate) const HEAP_CAP: usize = 1 << 30;

/// The system allocator, counting the live heap; an allocation that would take it past
/// [`HEAP_CAP`] aborts the binary (the test run fails) instead of being made.
pub(crate) struct Capped;

pub(crate) static LIVE: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // This thread's allocations less its frees, and the most that reached since it was reset
    // ([`heap_growth`]); per thread, so that targets running side by side do not mix.
    static THREAD_LIVE: Cell<isize> = const { Cell::new(0) };
    static THREAD_PEAK: Cell<isize> = const { Cell::new(0) };
}

pub(crate) fn over_cap() -> ! {
    use std::io::Write;
    // No formatting: this must not allocate.
    let _ = std::io::stderr()
        .write_all(b"fuzz: an allocation would take the live heap past 1 GiB; aborting\n");
    std::process::abort()
}

pub(crate) fn count(by: isize) {
    // `try_with`: a thread being torn down has no locals left, and frees still come.
    let _ = THREAD_LIVE.try_with(|live| {
        let now = live.get() + by;
        live.set(now);
        let _ = THREAD_PEAK.try_with(|peak| peak.set(peak.get().max(now)));
    });
}

pub(crate) fn grow(by: usize) {
    if LIVE.fetch_add(by, Ordering::Relaxed) + by > HEAP_CAP {
        over_cap();
    }
    count(by as isize);
}

pub(crate) fn shrink(by: usize) {
    LIVE.fetch_sub(by, Ordering::Relaxed);
    count(-(by as isize));
}

unsafe impl GlobalAlloc for Capped {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        grow(layout.size());
        System.alloc(layout)
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        grow(layout.size());
        System.alloc_zeroed(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        shrink(layout.size());
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > layout.size() {
            grow(new_size - layout.size());
        } else {
            shrink(layout.size() - new_size);
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
pub(crate) static ALLOCATOR: Capped = Capped;

/// The most this thread's heap grew above its level at the start, while `f` ran.
pub(crate) fn heap_growth<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let base = THREAD_LIVE.with(Cell::get);
    THREAD_PEAK.with(|p| p.set(base));
    let out = f();
    let peak = THREAD_PEAK.with(Cell::get);
    (out, (peak - base).max(0) as usize)
}

// ---------------------------------------------------------------------------------------------
// Inputs: real files, edited.

/// Where an edit lands: `raw` modulo the input's length (plus one, to append), or, with
/// `head`, modulo the length of its head (a binary format's header and metadata).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pos {
    raw: u32,
    head: bool,
}

impl Pos {
    fn at(self, len: usize, head: usize) -> usize {
        let span = if self.head { head.min(len) } else { len };
        self.raw as usize % (span + 1)
    }
}

/// Tokens a text format's edits write in: JSON structure, boundary numbers, names the parsers
/// know, and characters that end or escape strings.
pub(crate) const TOKENS: &[&str] = &[
    "\"",
    "{",
    "}",
    "[",
    "]",
    ",",
    ":",
    "null",
    "true",
    "false",
    "-1",
    "0",
    "1",
    "-0",
    "1e12",
    "1000000000000",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "-9223372036854775809",
    "1e400",
    "NaN",
    "inf",
    "0.5",
    "\\u0000",
    "\\ud800",
    "\n",
    " ",
    "\"policy\"",
    "\"encoder\"",
    "\"ours\"",
    "\"baseline\"",
    "\"concat\"",
    "\"adaptation\"",
    "\"window\"",
    "\"steps\"",
    "\"alpha\"",
    "\"kitchen:29\"",
    "\"bathroom:1\"",
    "\"Toaster\"",
    "\"val\"",
    "\"test\"",
    "\"train\"",
    "\"format_version\"",
    "\"episodes\"",
    "nan",
    "-inf",
];

/// Numbers the binary edits write in (little- or big-endian, 1, 2, 4 or 8 bytes).
pub(crate) const NUMBERS: &[u64] = &[
    0,
    1,
    2,
    24,
    255,
    256,
    65_535,
    0x7fff_ffff,
    0xffff_ffff,
    1 << 32,
    1_000_000_000_000,
    u64::MAX / 2,
    u64::MAX,
];

#[derive(Clone, Debug)]
pub(crate) enum Edit {
    Flip {
        at: Pos,
        bit: u8,
    },
    Set {
        at: Pos,
        byte: u8,
    },
    Insert {
        at: Pos,
        bytes: Vec<u8>,
    },
    /// Overwrite `replace` bytes at `at` with a token.
    Token {
        at: Pos,
        token: usize,
        replace: u8,
    },
    Number {
        at: Pos,
        value: usize,
        width: u8,
        big_endian: bool,
    },
    Delete {
        at: Pos,
        len: u16,
    },
    Cut {
        at: Pos,
    },
    /// Bytes of another seed, spliced in.
    Splice {
        at: Pos,
        seed: usize,
        from: u32,
        len: u16,
    },
}

pub(crate) fn pos() -> impl Strategy<Value = Pos> {
    (any::<u32>(), any::<bool>()).prop_map(|(raw, head)| Pos { raw, head })
}

pub(crate) fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        3 => (pos(), 0u8..8).prop_map(|(at, bit)| Edit::Flip { at, bit }),
        2 => (pos(), any::<u8>()).prop_map(|(at, byte)| Edit::Set { at, byte }),
        1 => (pos(), proptest::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(at, bytes)| Edit::Insert { at, bytes }),
        3 => (pos(), 0..TOKENS.len(), 0u8..8)
            .prop_map(|(at, token, replace)| Edit::Token { at, token, replace }),
        2 => (pos(), 0..NUMBERS.len(), prop_oneof![Just(1u8), Just(2), Just(4), Just(8)], any::<bool>())
            .prop_map(|(at, value, width, big_endian)| Edit::Number { at, value, width, big_endian }),
        2 => (pos(), 1u16..64).prop_map(|(at, len)| Edit::Delete { at, len }),
        1 => pos().prop_map(|at| Edit::Cut { at }),
        1 => (pos(), any::<usize>(), any::<u32>(), 1u16..256)
            .prop_map(|(at, seed, from, len)| Edit::Splice { at, seed, from, len }),
    ]
}

/// A target's input: a seed with edits, or raw bytes.
#[derive(Clone, Debug)]
pub(crate) enum Input {
    Edited { seed: usize, edits: Vec<Edit> },
    Raw(Vec<u8>),
}

pub(crate) fn input(seeds: usize) -> impl Strategy<Value = Input> {
    prop_oneof![
        12 => (0..seeds, proptest::collection::vec(edit(), 0..6))
            .prop_map(|(seed, edits)| Input::Edited { seed, edits }),
        1 => proptest::collection::vec(any::<u8>(), 0..512).prop_map(Input::Raw),
    ]
}

/// A target's corpus: each seed and the length of its head.
pub(crate) struct Corpus {
    pub(crate) seeds: Vec<(Vec<u8>, usize)>,
}

impl Corpus {
    pub(crate) fn text(seeds: Vec<Vec<u8>>) -> Corpus {
        Corpus {
            seeds: seeds
                .into_iter()
                .map(|s| {
                    let head = s.len();
                    (s, head)
                })
                .collect(),
        }
    }

    pub(crate) fn bytes(&self, input: &Input) -> Vec<u8> {
        let (seed, edits) = match input {
            Input::Raw(b) => return b.clone(),
            Input::Edited { seed, edits } => (*seed, edits),
        };
        let (base, head) = &self.seeds[seed];
        let mut b = base.clone();
        for e in edits {
            let len = b.len();
            match e {
                Edit::Flip { at, bit } => {
                    let i = at.at(len, *head);
                    if i < len {
                        b[i] ^= 1 << bit;
                    }
                }
                Edit::Set { at, byte } => {
                    let i = at.at(len, *head);
                    if i < len {
                        b[i] = *byte;
                    }
                }
                Edit::Insert { at, bytes } => {
                    let i = at.at(len, *head);
                    b.splice(i..i, bytes.iter().copied());
                }
                Edit::Token { at, token, replace } => {
                    let i = at.at(len, *head);
                    let end = (i + *replace as usize).min(len);
                    b.splice(i..end, TOKENS[*token].bytes());
                }
                Edit::Number {
                    at,
                    value,
                    width,
                    big_endian,
                } => {
                    let v = NUMBERS[*value];
                    let w = *width as usize;
                    let bytes: Vec<u8> = if *big_endian {
                        v.to_be_bytes()[8 - w..].to_vec()
                    } else {
                        v.to_le_bytes()[..w].to_vec()
                    };
                    let i = at.at(len, *head);
                    let end = (i + w).min(len);
                    b.splice(i..end, bytes);
                }
                Edit::Delete { at, len: n } => {
                    let i = at.at(len, *head);
                    let end = (i + *n as usize).min(len);
                    b.drain(i..end);
                }
                Edit::Cut { at } => b.truncate(at.at(len, *head)),
                Edit::Splice {
                    at,
                    seed,
                    from,
                    len: n,
                } => {
                    let (other, _) = &self.seeds[seed % self.seeds.len()];
                    if !other.is_empty() {
                        let s = *from as usize % other.len();
                        let piece = &other[s..(s + *n as usize).min(other.len())];
                        let i = at.at(len, *head);
                        b.splice(i..i, piece.iter().copied());
                    }
                }
            }
        }
        b
    }
}

// ---------------------------------------------------------------------------------------------
// The driver.

pub(crate) enum Budget {
    Inputs(u64),
    Seconds(f64),
}

pub(crate) fn budget() -> Budget {
    let env = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
    if let Some(n) = env("SPATIAL_NAV_FUZZ_INPUTS") {
        return Budget::Inputs(n.parse().expect("SPATIAL_NAV_FUZZ_INPUTS is a count"));
    }
    let s = env("SPATIAL_NAV_FUZZ_SECONDS").map_or(4.0, |s| {
        s.parse()
            .expect("SPATIAL_NAV_FUZZ_SECONDS is a number of seconds")
    });
    Budget::Seconds(s)
}

pub(crate) const CHUNK: u32 = 256;

/// Runs `check` on the target's stream of inputs until the budget is spent; `check` returns
/// whether the input was accepted (parsed and loaded), which is counted. A panic fails the
/// test with the shrunk input (written to target/fuzz-failures/<name>.txt).
pub(crate) fn drive<S: Strategy>(
    name: &str,
    strategy: S,
    show: impl Fn(&S::Value) -> String,
    check: impl Fn(&S::Value) -> bool,
) {
    let budget = budget();
    let started = Instant::now();
    let accepted = Cell::new(0u64);
    let mut done = 0u64;
    let mut chunk = 0u64;
    let ((), growth) = heap_growth(|| loop {
        let more = match budget {
            Budget::Inputs(n) => done < n,
            Budget::Seconds(s) => started.elapsed().as_secs_f64() < s,
        };
        if !more {
            break;
        }
        let cases = match budget {
            Budget::Inputs(n) => (n - done).min(CHUNK as u64) as u32,
            Budget::Seconds(_) => CHUNK,
        };
        let mut seed = [0u8; 32];
        seed[..8].copy_from_slice(&chunk.to_le_bytes());
        for (i, b) in name.bytes().enumerate().take(24) {
            seed[8 + i] = b;
        }
        let config = Config {
            cases,
            failure_persistence: None,
            max_shrink_iters: 4096,
            ..Config::default()
        };
        let mut runner =
            TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &seed));
        let result = runner.run(&strategy, |v| {
            if check(&v) {
                accepted.set(accepted.get() + 1);
            }
            Ok(())
        });
        if let Err(e) = result {
            let shown = match &e {
                TestError::Fail(reason, v) => format!("{reason}\n{}", show(v)),
                TestError::Abort(reason) => format!("aborted: {reason}"),
            };
            let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-failures");
            let _ = std::fs::create_dir_all(&dir);
            let file = dir.join(format!("{name}.txt"));
            let _ = std::fs::write(&file, &shown);
            panic!(
                "fuzz target {name} failed in chunk {chunk} (input {} of the stream; shrunk input in {}):\n{shown}",
                done,
                file.display()
            );
        }
        done += cases as u64;
        chunk += 1;
    });
    let secs = started.elapsed().as_secs_f64();
    println!(
        "fuzz {name}: {done} inputs in {secs:.1} s ({:.0} inputs/s), {} accepted, live heap +{:.1} MiB at most",
        done as f64 / secs,
        accepted.get(),
        growth as f64 / (1 << 20) as f64
    );
}

/// [`drive`] over a corpus of byte seeds.
pub(crate) fn fuzz_bytes(name: &str, corpus: Corpus, check: impl Fn(&[u8]) -> bool) {
    assert!(!corpus.seeds.is_empty(), "{name}: an empty corpus");
    // Edits of inputs that load reach the checks past parsing; a corpus of which nothing loads
    // would test refusals only.
    assert!(
        corpus.seeds.iter().any(|(seed, _)| check(seed)),
        "{name}: no seed of the corpus is accepted unedited"
    );
    let n = corpus.seeds.len();
    drive(
        name,
        input(n),
        |i| {
            let b = corpus.bytes(i);
            format!(
                "{i:?}\nbytes ({}): {}",
                b.len(),
                String::from_utf8_lossy(&b[..b.len().min(4096)])
            )
        },
        |i| check(&corpus.bytes(i)),
    );
}

pub(crate) fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}
