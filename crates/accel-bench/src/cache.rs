//! On-disk cache of reference answers (Embree, brute force, exact), verified on every load.
//!
//! Tracing the references is the slow part of `run` on large ray sets (the exact reference above
//! all), and their answers depend only on the scene, the rays, the query kind, the reference's
//! identity and the code that computes them. [`RefKey`] is exactly that tuple; [`RefCache`]
//! stores one answer set per key in `<dir>/<blake3 of the key, hex>.ref` (default
//! [`DEFAULT_DIR`]).
//!
//! Nothing read back is trusted: an entry repeats its whole key in the header and ends with a
//! BLAKE3 checksum of everything before it, and [`RefCache::load`] checks the magic, the format
//! version, the key, the count, the payload's size and every record before it answers. An entry
//! that fails is logged (`cache: entry X corrupt (reason); recomputing`), deleted and reported as
//! a miss, so the caller recomputes it. [`RefCache::store`] writes a temporary file in the same
//! folder and renames it into place, so a reader never sees half an entry, a crash leaves at
//! worst a stray `.*.tmp` file (never read) and two writers of one key both leave a valid entry.
//!
//! # Format (version [`FORMAT_VERSION`], little-endian)
//! ```text
//! 0    8  magic b"ACCELREF"
//! 8    4  format version (u32)
//! 12   1  query kind (0 closest, 1 any)
//! 13   8  count: rays = records (u64)
//! 21   4  key length k (u32)
//! 25   k  the key (RefKey::encode: scene hash, rays digest, count, kind, code digest, reference)
//! ..      payload: closest: per ray 17 bytes, present flag (0/1) then t, u, v bits and prim
//!         (u32 each; all zero when absent); any: per ray one byte (0/1)
//! end 32  BLAKE3 of every byte before it
//! ```
//!
//! # Code identity
//! A key includes a digest of the sources that define the reference's answers, embedded at
//! compile time with `include_str!` ([`Reference::code_digest`]): a change to one of them makes a
//! new key, so stale answers are never read, only left behind (`rm -rf .cache/references` clears
//! them). The lists are explicit: **a new source file that the answers depend on must be added to
//! its list** (a test fails when a file appears in `exact/`, `structures/bruteforce/`,
//! `oracle/src/embree/` or `oracle/src/rtc/` that is neither listed nor named as not
//! answer-defining).

use crate::trace::Answers;
use accel_core::{Hit, Ray};
use anyhow::{bail, Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

/// Default cache folder, relative to the current directory (git-ignored).
pub const DEFAULT_DIR: &str = ".cache/references";

/// Version of the entry format; entries of another version are treated as corrupt.
pub const FORMAT_VERSION: u32 = 1;

/// First bytes of every entry.
const MAGIC: &[u8; 8] = b"ACCELREF";

/// Bytes before the key: magic, version, kind, count, key length.
const FIXED_HEADER: usize = 8 + 4 + 1 + 8 + 4;

/// Bytes of the trailing checksum.
const CHECKSUM: usize = 32;

/// Bytes of one closest-hit record: flag, t, u, v, prim.
const CLOSEST_RECORD: usize = 1 + 4 * 4;

/// Sources every reference's answers pass through: `Ray::is_well_formed`, `Hit` and its tie-break
/// (`geom`), the batch facade and its ill-formed-ray guard (`accel`).
const COMMON_SOURCES: &[(&str, &str)] = &[
    (
        "accel-core/src/geom.rs",
        include_str!("../../accel-core/src/geom.rs"),
    ),
    (
        "accel-core/src/accel.rs",
        include_str!("../../accel-core/src/accel.rs"),
    ),
];

/// Embree's answers depend on the library (its identity string) and on our wrapper only: the
/// version-generic one (`rtc`: the queries, the rays handed over, the hits read back) and its
/// Embree 4 binding and layouts (`embree`). Only Embree 4's answers are cached.
const EMBREE_SOURCES: &[(&str, &str)] = &[
    ("oracle/src/rtc.rs", include_str!("../../oracle/src/rtc.rs")),
    (
        "oracle/src/rtc/abi.rs",
        include_str!("../../oracle/src/rtc/abi.rs"),
    ),
    (
        "oracle/src/embree.rs",
        include_str!("../../oracle/src/embree.rs"),
    ),
    (
        "oracle/src/embree/abi.rs",
        include_str!("../../oracle/src/embree/abi.rs"),
    ),
];

/// Brute force: its loop and the kernels.
const BRUTEFORCE_SOURCES: &[(&str, &str)] = &[
    (
        "accel-core/src/kernel.rs",
        include_str!("../../accel-core/src/kernel.rs"),
    ),
    (
        "accel-core/src/structures/bruteforce/mod.rs",
        include_str!("../../accel-core/src/structures/bruteforce/mod.rs"),
    ),
];

/// The exact reference: its culling hierarchy and traversal (`mod.rs`) and the exact test
/// (`arith.rs`). `figures.rs` only reads answers and is left out on purpose.
const EXACT_SOURCES: &[(&str, &str)] = &[
    (
        "accel-core/src/exact/mod.rs",
        include_str!("../../accel-core/src/exact/mod.rs"),
    ),
    (
        "accel-core/src/exact/arith.rs",
        include_str!("../../accel-core/src/exact/arith.rs"),
    ),
];

/// BLAKE3 of a list of (path, contents), each length-prefixed so no two lists collide by
/// shifting bytes between neighbours.
fn sources_digest(lists: &[&[(&str, &str)]]) -> [u8; 32] {
    let mut h = blake3::Hasher::new();
    for &(path, text) in lists.iter().flat_map(|l| l.iter()) {
        h.update(&(path.len() as u64).to_le_bytes());
        h.update(path.as_bytes());
        h.update(&(text.len() as u64).to_le_bytes());
        h.update(text.as_bytes());
    }
    *h.finalize().as_bytes()
}

/// The query kind of a ray set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Query {
    /// Closest hit.
    Closest,
    /// Any hit (occlusion).
    Any,
}

impl Query {
    /// The kind of a ray set from its `any_hit` flag.
    pub fn from_any_hit(any_hit: bool) -> Query {
        if any_hit {
            Query::Any
        } else {
            Query::Closest
        }
    }

    /// The kind of an answer set.
    pub fn of(answers: &Answers) -> Query {
        match answers {
            Answers::Closest(_) => Query::Closest,
            Answers::Any(_) => Query::Any,
        }
    }

    fn byte(self) -> u8 {
        match self {
            Query::Closest => 0,
            Query::Any => 1,
        }
    }
}

/// Which reference computed the answers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Reference {
    /// Embree, named by the caller as `embree-<version>-<isa>-<quality>-<fast|robust>` ([`Reference::embree`]).
    Embree(String),
    /// Brute force with the named kernel (`mt`, `watertight`).
    BruteForce(String),
    /// The exact reference.
    Exact,
}

impl Reference {
    /// Embree's identity from its version, pinned ISA, build quality and robust flag.
    pub fn embree(version: &str, isa: &str, quality: &str, robust: bool) -> Reference {
        let mode = if robust { "robust" } else { "fast" };
        Reference::Embree(format!("embree-{version}-{isa}-{quality}-{mode}"))
    }

    /// The identity string stored in the key (`embree-4.4.0-avx2-high-fast`, `bruteforce-mt`, `exact`).
    pub fn identity(&self) -> String {
        match self {
            Reference::Embree(id) => id.clone(),
            Reference::BruteForce(kernel) => format!("bruteforce-{kernel}"),
            Reference::Exact => "exact".into(),
        }
    }

    /// BLAKE3 of the sources (embedded at compile time) that define this reference's answers.
    pub fn code_digest(&self) -> [u8; 32] {
        static DIGESTS: OnceLock<[[u8; 32]; 3]> = OnceLock::new();
        let d = DIGESTS.get_or_init(|| {
            [
                sources_digest(&[COMMON_SOURCES, EMBREE_SOURCES]),
                sources_digest(&[COMMON_SOURCES, BRUTEFORCE_SOURCES]),
                sources_digest(&[COMMON_SOURCES, EXACT_SOURCES]),
            ]
        });
        match self {
            Reference::Embree(_) => d[0],
            Reference::BruteForce(_) => d[1],
            Reference::Exact => d[2],
        }
    }
}

/// Everything a reference answer set depends on; two equal keys have the same answers.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RefKey {
    /// `Scene::content_hash()`.
    scene: u64,
    /// BLAKE3 of every ray's bits, in order.
    rays: [u8; 32],
    /// Number of rays.
    n_rays: u64,
    /// Closest or any hit.
    query: Query,
    /// [`Reference::code_digest`].
    code: [u8; 32],
    /// [`Reference::identity`].
    reference: String,
}

impl RefKey {
    /// The key of `reference`'s answers to `rays` (all of whose bits are hashed) on the scene with `scene_hash`.
    pub fn new(scene_hash: u64, rays: &[Ray], query: Query, reference: &Reference) -> RefKey {
        RefKey {
            scene: scene_hash,
            rays: rays_digest(rays),
            n_rays: rays.len() as u64,
            query,
            code: reference.code_digest(),
            reference: reference.identity(),
        }
    }

    /// The canonical bytes of the key (stored in the entry's header, hashed for its name).
    fn encode(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(8 + 32 + 8 + 1 + 32 + 4 + self.reference.len());
        b.extend_from_slice(&self.scene.to_le_bytes());
        b.extend_from_slice(&self.rays);
        b.extend_from_slice(&self.n_rays.to_le_bytes());
        b.push(self.query.byte());
        b.extend_from_slice(&self.code);
        b.extend_from_slice(&(self.reference.len() as u32).to_le_bytes());
        b.extend_from_slice(self.reference.as_bytes());
        b
    }

    /// The entry's file name: the key's BLAKE3 digest in hex, `.ref`.
    fn file_name(&self) -> String {
        format!("{}.ref", blake3::hash(&self.encode()).to_hex())
    }
}

/// BLAKE3 of the ray count and every ray's `org`, `dir`, `t_min`, `t_max` f32 bits, in order.
fn rays_digest(rays: &[Ray]) -> [u8; 32] {
    let mut h = blake3::Hasher::new();
    h.update(&(rays.len() as u64).to_le_bytes());
    let mut buf = [0u8; 32];
    for r in rays {
        let words = [
            r.org.x, r.org.y, r.org.z, r.dir.x, r.dir.y, r.dir.z, r.t_min, r.t_max,
        ];
        for (chunk, w) in buf.chunks_exact_mut(4).zip(words) {
            chunk.copy_from_slice(&w.to_bits().to_le_bytes());
        }
        h.update(&buf);
    }
    *h.finalize().as_bytes()
}

/// Hits, misses and corrupt entries seen by one cache.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CacheStats {
    /// Loads answered from disk.
    pub hits: u64,
    /// Loads not answered (absent, unreadable or corrupt entry, or cache disabled).
    pub misses: u64,
    /// Of the misses, entries that failed verification (and were deleted).
    pub corrupt: u64,
}

impl std::fmt::Display for CacheStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "reference cache: {} hits, {} misses ({} corrupt)",
            self.hits, self.misses, self.corrupt
        )
    }
}

/// The on-disk cache of reference answers (or a disabled one that stores nothing).
#[derive(Debug, Default)]
pub struct RefCache {
    /// The folder, `None` when disabled.
    dir: Option<PathBuf>,
    hits: AtomicU64,
    misses: AtomicU64,
    corrupt: AtomicU64,
}

impl RefCache {
    /// A cache in `dir` (made on the first store).
    pub fn new(dir: impl Into<PathBuf>) -> RefCache {
        RefCache {
            dir: Some(dir.into()),
            ..RefCache::default()
        }
    }

    /// A cache that never loads nor stores (every load is a miss).
    pub fn disabled() -> RefCache {
        RefCache::default()
    }

    /// The folder, `None` when disabled.
    pub fn dir(&self) -> Option<&Path> {
        self.dir.as_deref()
    }

    /// Counts of hits, misses and corrupt entries so far.
    pub fn stats(&self) -> CacheStats {
        CacheStats {
            hits: self.hits.load(Ordering::Relaxed),
            misses: self.misses.load(Ordering::Relaxed),
            corrupt: self.corrupt.load(Ordering::Relaxed),
        }
    }

    fn path(&self, key: &RefKey) -> Option<PathBuf> {
        self.dir.as_ref().map(|d| d.join(key.file_name()))
    }

    /// The answers stored for `key` (`n_rays` of them), or `None` (absent, or corrupt: logged and deleted).
    pub fn load(&self, key: &RefKey, n_rays: usize) -> Option<Answers> {
        let found = self.path(key).and_then(|path| match std::fs::read(&path) {
            Ok(bytes) => match decode(&bytes, key, n_rays) {
                Ok(a) => Some(a),
                Err(reason) => {
                    eprintln!(
                        "cache: entry {} corrupt ({reason}); recomputing",
                        path.display()
                    );
                    self.corrupt.fetch_add(1, Ordering::Relaxed);
                    let _ = std::fs::remove_file(&path);
                    None
                }
            },
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => {
                eprintln!(
                    "cache: entry {} unreadable ({e}); recomputing",
                    path.display()
                );
                None
            }
        });
        let counter = if found.is_some() {
            &self.hits
        } else {
            &self.misses
        };
        counter.fetch_add(1, Ordering::Relaxed);
        found
    }

    /// Write `answers` as the entry of `key`, atomically (temporary file in the folder, then rename).
    pub fn store(&self, key: &RefKey, answers: &Answers) -> Result<()> {
        let (Some(dir), Some(path)) = (self.dir.as_deref(), self.path(key)) else {
            return Ok(());
        };
        let bytes = encode(key, answers)?;
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating the cache folder {}", dir.display()))?;
        let mut tmp = tempfile::Builder::new()
            .prefix(".")
            .suffix(".tmp")
            .tempfile_in(dir)
            .with_context(|| format!("creating a temporary file in {}", dir.display()))?;
        tmp.write_all(&bytes)?;
        tmp.as_file().sync_all()?;
        {
            use std::os::unix::fs::PermissionsExt;
            tmp.as_file()
                .set_permissions(std::fs::Permissions::from_mode(0o644))?;
        }
        tmp.persist(&path)
            .with_context(|| format!("renaming into {}", path.display()))?;
        Ok(())
    }

    /// The cached answers of `key`, or `f()`'s, stored (a failed store is logged, not fatal); `true` on a hit.
    pub fn get_or_compute(
        &self,
        key: &RefKey,
        n_rays: usize,
        f: impl FnOnce() -> Answers,
    ) -> (Answers, bool) {
        if let Some(a) = self.load(key, n_rays) {
            return (a, true);
        }
        let a = f();
        if self.dir.is_some() {
            let stored = if answers_len(&a) != n_rays {
                Err(anyhow::anyhow!(
                    "{} answers for {n_rays} rays",
                    answers_len(&a)
                ))
            } else {
                self.store(key, &a)
            };
            if let Err(e) = stored {
                eprintln!("cache: entry {} not stored: {e:#}", key.file_name());
            }
        }
        (a, false)
    }
}

/// Number of answers in a set.
fn answers_len(a: &Answers) -> usize {
    match a {
        Answers::Closest(h) => h.len(),
        Answers::Any(b) => b.len(),
    }
}

/// The bytes of the entry of `key` holding `answers`.
fn encode(key: &RefKey, answers: &Answers) -> Result<Vec<u8>> {
    let query = Query::of(answers);
    if query != key.query {
        bail!("{query:?} answers for a {:?} key", key.query);
    }
    let n = answers_len(answers);
    if n as u64 != key.n_rays {
        bail!("{n} answers for a key of {} rays", key.n_rays);
    }
    let k = key.encode();
    let record = match answers {
        Answers::Closest(_) => CLOSEST_RECORD,
        Answers::Any(_) => 1,
    };
    let mut b = Vec::with_capacity(FIXED_HEADER + k.len() + n * record + CHECKSUM);
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    b.push(query.byte());
    b.extend_from_slice(&(n as u64).to_le_bytes());
    b.extend_from_slice(&(k.len() as u32).to_le_bytes());
    b.extend_from_slice(&k);
    match answers {
        Answers::Closest(hits) => {
            for h in hits {
                match h {
                    Some(h) => {
                        b.push(1);
                        for w in [h.t.to_bits(), h.u.to_bits(), h.v.to_bits(), h.prim] {
                            b.extend_from_slice(&w.to_le_bytes());
                        }
                    }
                    None => b.extend_from_slice(&[0; CLOSEST_RECORD]),
                }
            }
        }
        Answers::Any(any) => b.extend(any.iter().map(|&x| x as u8)),
    }
    let sum = blake3::hash(&b);
    b.extend_from_slice(sum.as_bytes());
    Ok(b)
}

/// A little-endian u32 at `at` (the caller checked the length).
fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}

/// Verify an entry against `key` and `n_rays` and read its answers; `Err` names what is wrong.
fn decode(b: &[u8], key: &RefKey, n_rays: usize) -> std::result::Result<Answers, String> {
    if b.len() < FIXED_HEADER + CHECKSUM {
        return Err(format!("truncated: {} bytes", b.len()));
    }
    if &b[..8] != MAGIC {
        return Err("wrong magic".into());
    }
    let version = u32_at(b, 8);
    if version != FORMAT_VERSION {
        return Err(format!(
            "format version {version}, expected {FORMAT_VERSION}"
        ));
    }
    let (body, sum) = b.split_at(b.len() - CHECKSUM);
    if blake3::hash(body) != blake3::Hash::from(<[u8; 32]>::try_from(sum).expect("32 bytes")) {
        return Err("checksum mismatch (truncated or altered)".into());
    }
    let kind = body[12];
    let count = u64::from_le_bytes(body[13..21].try_into().expect("8 bytes"));
    let key_len = u32_at(body, 21) as usize;
    let expected = key.encode();
    if body.get(FIXED_HEADER..FIXED_HEADER + key_len) != Some(&expected[..]) {
        return Err("key mismatch (another key's entry)".into());
    }
    if kind != key.query.byte() {
        return Err(format!(
            "query kind byte {kind}, expected {}",
            key.query.byte()
        ));
    }
    if count != n_rays as u64 || count != key.n_rays {
        return Err(format!(
            "count {count}, expected {n_rays} (key: {})",
            key.n_rays
        ));
    }
    let payload = &body[FIXED_HEADER + key_len..];
    let record = match key.query {
        Query::Closest => CLOSEST_RECORD,
        Query::Any => 1,
    };
    if payload.len() as u64 != count * record as u64 {
        return Err(format!(
            "payload of {} bytes, expected {count} × {record}",
            payload.len()
        ));
    }
    match key.query {
        Query::Any => payload
            .iter()
            .enumerate()
            .map(|(i, &x)| match x {
                0 => Ok(false),
                1 => Ok(true),
                _ => Err(format!("ray {i}: any-hit byte {x}")),
            })
            .collect::<std::result::Result<_, _>>()
            .map(Answers::Any),
        Query::Closest => payload
            .chunks_exact(CLOSEST_RECORD)
            .enumerate()
            .map(|(i, r)| match r[0] {
                0 if r[1..].iter().all(|&x| x == 0) => Ok(None),
                0 => Err(format!("ray {i}: a miss with hit data")),
                1 => Ok(Some(Hit {
                    t: f32::from_bits(u32_at(r, 1)),
                    u: f32::from_bits(u32_at(r, 5)),
                    v: f32::from_bits(u32_at(r, 9)),
                    prim: u32_at(r, 13),
                })),
                x => Err(format!("ray {i}: present flag {x}")),
            })
            .collect::<std::result::Result<_, _>>()
            .map(Answers::Closest),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use accel_core::Vec3;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64;
    use std::cell::Cell;

    fn rays(n: usize, seed: u64) -> Vec<Ray> {
        let mut rng = Pcg64::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let v = |rng: &mut Pcg64| Vec3::new(rng.gen(), rng.gen(), rng.gen());
                Ray::new(v(&mut rng), v(&mut rng) - 0.5, 0.0, f32::INFINITY)
            })
            .collect()
    }

    /// A non-NaN f32 from random bits (infinities, negatives and subnormals included).
    fn any_f32(rng: &mut Pcg64) -> f32 {
        loop {
            let x = f32::from_bits(rng.gen());
            if !x.is_nan() {
                return x;
            }
        }
    }

    /// Random hits and misses, then the edge values.
    fn closest_answers(n: usize, seed: u64) -> Answers {
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut hits: Vec<Option<Hit>> = (0..n.saturating_sub(6))
            .map(|_| {
                rng.gen_bool(0.7).then(|| Hit {
                    t: any_f32(&mut rng),
                    prim: rng.gen(),
                    u: any_f32(&mut rng),
                    v: any_f32(&mut rng),
                })
            })
            .collect();
        let edge = |t: f32, prim, u: f32, v: f32| Some(Hit { t, prim, u, v });
        hits.extend([
            edge(f32::INFINITY, u32::MAX, -0.0, -0.0),
            edge(0.0, 0, 0.0, -0.0),
            edge(-0.0, 1, -0.0, 0.0),
            edge(f32::from_bits(1), 7, f32::MIN_POSITIVE, f32::MAX),
            edge(f32::MAX, 3, 1.0, f32::NEG_INFINITY),
            None,
        ]);
        hits.truncate(n);
        Answers::Closest(hits)
    }

    fn any_answers(n: usize, seed: u64) -> Answers {
        let mut rng = Pcg64::seed_from_u64(seed);
        Answers::Any((0..n).map(|_| rng.gen()).collect())
    }

    /// Every bit of an answer set, for bit-for-bit comparisons.
    fn bits(a: &Answers) -> (Query, Vec<Option<[u32; 4]>>, Vec<bool>) {
        match a {
            Answers::Closest(h) => (
                Query::Closest,
                h.iter()
                    .map(|h| h.map(|h| [h.t.to_bits(), h.u.to_bits(), h.v.to_bits(), h.prim]))
                    .collect(),
                vec![],
            ),
            Answers::Any(b) => (Query::Any, vec![], b.clone()),
        }
    }

    fn copy(a: &Answers) -> Answers {
        match a {
            Answers::Closest(h) => Answers::Closest(h.clone()),
            Answers::Any(b) => Answers::Any(b.clone()),
        }
    }

    const N: usize = 300;

    fn fixture(query: Query) -> (Vec<Ray>, RefKey, Answers) {
        let r = rays(N, 1);
        let key = RefKey::new(0xdead_beef, &r, query, &Reference::Exact);
        let a = match query {
            Query::Closest => closest_answers(N, 2),
            Query::Any => any_answers(N, 2),
        };
        (r, key, a)
    }

    #[test]
    fn round_trip_bit_for_bit() {
        let dir = tempfile::tempdir().unwrap();
        let cache = RefCache::new(dir.path().join("sub/refs"));
        for query in [Query::Closest, Query::Any] {
            let (_, key, a) = fixture(query);
            assert!(cache.load(&key, N).is_none());
            cache.store(&key, &a).unwrap();
            let back = cache.load(&key, N).expect("stored entry loads");
            assert_eq!(bits(&back), bits(&a));
        }
        // The edge values are in the closest set.
        let Answers::Closest(h) = fixture(Query::Closest).2 else {
            unreachable!()
        };
        assert!(h.iter().flatten().any(|h| h.t == f32::INFINITY));
        assert!(h
            .iter()
            .flatten()
            .any(|h| h.u.to_bits() == (-0.0f32).to_bits()));
        assert!(h.iter().any(|h| h.is_none()));
        // Empty sets too.
        let key = RefKey::new(1, &[], Query::Any, &Reference::Exact);
        cache.store(&key, &Answers::Any(vec![])).unwrap();
        assert_eq!(
            bits(&cache.load(&key, 0).unwrap()),
            bits(&Answers::Any(vec![]))
        );
        assert_eq!(
            cache.stats(),
            CacheStats {
                hits: 3,
                misses: 2,
                corrupt: 0
            }
        );
        // No temporary file is left behind.
        let names: Vec<_> = std::fs::read_dir(cache.dir().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names.len(), 3, "{names:?}");
        assert!(names
            .iter()
            .all(|n| n.ends_with(".ref") && n.len() == 64 + 4));
    }

    #[test]
    fn every_key_part_matters() {
        let dir = tempfile::tempdir().unwrap();
        let cache = RefCache::new(dir.path());
        let (r, key, a) = fixture(Query::Closest);
        cache.store(&key, &a).unwrap();
        let mut moved = r.clone();
        moved[N - 1].t_max = f32::MAX; // one field of the last ray
        let mut signed = r.clone();
        signed[0].dir.x = -signed[0].dir.x; // one sign bit of the first ray
        let mut code = key.clone();
        code.code[0] ^= 1;
        let others = [
            RefKey::new(0xdead_beee, &r, Query::Closest, &Reference::Exact),
            RefKey::new(0xdead_beef, &moved, Query::Closest, &Reference::Exact),
            RefKey::new(0xdead_beef, &signed, Query::Closest, &Reference::Exact),
            RefKey::new(0xdead_beef, &r[..N - 1], Query::Closest, &Reference::Exact),
            RefKey::new(0xdead_beef, &r, Query::Any, &Reference::Exact),
            RefKey::new(
                0xdead_beef,
                &r,
                Query::Closest,
                &Reference::BruteForce("watertight".into()),
            ),
            RefKey::new(
                0xdead_beef,
                &r,
                Query::Closest,
                &Reference::embree("4.4.0", "avx2", "high", false),
            ),
            code,
        ];
        for (i, other) in others.iter().enumerate() {
            assert_ne!(other.file_name(), key.file_name(), "key {i}");
            assert!(cache.load(other, N).is_none(), "key {i}");
        }
        assert_eq!(cache.stats().misses, others.len() as u64);
        assert!(cache.load(&key, N).is_some(), "the original still loads");
        // A count other than the key's is refused, with no harm to the entry.
        assert!(decode(&encode(&key, &a).unwrap(), &key, N - 1).is_err());
    }

    #[test]
    fn references_and_code_identity() {
        let fast = Reference::embree("4.4.0", "avx2", "high", false);
        let robust = Reference::embree("4.4.0", "avx2", "high", true);
        assert_eq!(fast.identity(), "embree-4.4.0-avx2-high-fast");
        assert_eq!(robust.identity(), "embree-4.4.0-avx2-high-robust");
        assert_eq!(
            Reference::BruteForce("mt".into()).identity(),
            "bruteforce-mt"
        );
        assert_eq!(Reference::Exact.identity(), "exact");
        assert_eq!(Query::from_any_hit(true), Query::Any);
        assert_eq!(Query::from_any_hit(false), Query::Closest);
        // One digest per family of sources; Embree's modes share theirs.
        assert_eq!(fast.code_digest(), robust.code_digest());
        let d = [
            fast.code_digest(),
            Reference::BruteForce("mt".into()).code_digest(),
            Reference::Exact.code_digest(),
        ];
        assert!(d[0] != d[1] && d[1] != d[2] && d[0] != d[2]);
        // A changed source changes the digest, and bytes cannot move between path and text.
        assert_ne!(
            sources_digest(&[&[("a", "x")]]),
            sources_digest(&[&[("a", "y")]])
        );
        assert_ne!(
            sources_digest(&[&[("ab", "c")]]),
            sources_digest(&[&[("a", "bc")]])
        );
    }

    /// Every source file in the folders whose files define answers is listed, or named here as
    /// not answer-defining: adding a file there fails this test until it is put in a list.
    #[test]
    fn source_lists_are_complete() {
        let listed: Vec<&str> = [
            COMMON_SOURCES,
            EMBREE_SOURCES,
            BRUTEFORCE_SOURCES,
            EXACT_SOURCES,
        ]
        .iter()
        .flat_map(|l| l.iter().map(|(p, _)| *p))
        .collect();
        let not_answers = ["accel-core/src/exact/figures.rs"];
        let crates = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
        for folder in [
            "accel-core/src/exact",
            "accel-core/src/structures/bruteforce",
            "oracle/src/embree",
            "oracle/src/rtc",
        ] {
            for e in std::fs::read_dir(Path::new(crates).join(folder)).unwrap() {
                let name = format!("{folder}/{}", e.unwrap().file_name().to_string_lossy());
                assert!(
                    listed.contains(&name.as_str()) || not_answers.contains(&name.as_str()),
                    "{name} is in no source list of cache.rs"
                );
            }
        }
        for (path, text) in listed.iter().zip(
            [
                COMMON_SOURCES,
                EMBREE_SOURCES,
                BRUTEFORCE_SOURCES,
                EXACT_SOURCES,
            ]
            .iter()
            .flat_map(|l| l.iter().map(|(_, t)| *t)),
        ) {
            let on_disk = std::fs::read_to_string(Path::new(crates).join(path)).unwrap();
            assert_eq!(on_disk, text, "{path}: the embedded copy is the file");
        }
    }

    /// Rewrite the checksum after a deliberate change, so a later check has to catch it.
    fn reseal(b: &mut Vec<u8>) {
        b.truncate(b.len() - CHECKSUM);
        let sum = blake3::hash(b);
        b.extend_from_slice(sum.as_bytes());
    }

    #[test]
    fn every_corruption_is_caught_and_recomputed() {
        let dir = tempfile::tempdir().unwrap();
        let cache = RefCache::new(dir.path());
        let (r, key, a) = fixture(Query::Closest);
        let other = RefKey::new(
            0xdead_beef,
            &r,
            Query::Closest,
            &Reference::embree("4.4.0", "avx2", "high", true),
        );
        let other_bytes = encode(&other, &a).unwrap();
        let good = encode(&key, &a).unwrap();
        let header = FIXED_HEADER + key.encode().len();
        type Damage = Box<dyn Fn(&mut Vec<u8>)>;
        fn d(f: impl Fn(&mut Vec<u8>) + 'static) -> Damage {
            Box::new(f)
        }
        let cases: Vec<(&str, Damage)> = vec![
            (
                "checksum",
                d(move |b| b[header + 5 * CLOSEST_RECORD + 2] ^= 0x10),
            ),
            ("checksum", d(|b| b.truncate(b.len() - 1))),
            ("checksum", d(move |b| b.truncate(header + 17))),
            ("truncated", d(|b| b.truncate(20))),
            ("truncated", d(|b| b.clear())),
            ("checksum", d(|b| b[13] ^= 1)),
            (
                "count",
                d(|b| {
                    b[13] ^= 1;
                    reseal(b)
                }),
            ),
            ("magic", d(|b| b[0] = b'X')),
            (
                "version",
                d(|b| {
                    b[8] = 2;
                    reseal(b)
                }),
            ),
            (
                "kind",
                d(|b| {
                    b[12] = 1;
                    reseal(b)
                }),
            ),
            (
                "flag",
                d(move |b| {
                    b[header] = 2;
                    reseal(b)
                }),
            ),
            (
                "miss with hit data",
                d(move |b| {
                    let i = header + (N - 1) * CLOSEST_RECORD + 3;
                    b[i] = 1;
                    reseal(b)
                }),
            ),
            ("key mismatch", d(move |b| b.clone_from(&other_bytes))),
            (
                "payload",
                d(|b| {
                    b.insert(b.len() - CHECKSUM, 0);
                    reseal(b)
                }),
            ),
        ];
        let path = dir.path().join(key.file_name());
        for (i, (reason, damage)) in cases.iter().enumerate() {
            let mut bytes = good.clone();
            damage(&mut bytes);
            let err = decode(&bytes, &key, N)
                .err()
                .unwrap_or_else(|| panic!("case {i} passed"));
            assert!(
                err.contains(reason),
                "case {i}: {err:?} should say {reason:?}"
            );
            std::fs::write(&path, &bytes).unwrap();
            assert!(cache.load(&key, N).is_none(), "case {i}");
            assert!(!path.exists(), "case {i}: the corrupt entry is deleted");
            std::fs::write(&path, &bytes).unwrap();
            let calls = Cell::new(0);
            let (got, hit) = cache.get_or_compute(&key, N, || {
                calls.set(calls.get() + 1);
                copy(&a)
            });
            assert!(!hit && calls.get() == 1, "case {i}: recomputed");
            assert_eq!(bits(&got), bits(&a));
            assert_eq!(
                std::fs::read(&path).unwrap(),
                good,
                "case {i}: rewritten valid"
            );
            let (again, hit) = cache.get_or_compute(&key, N, || unreachable!());
            assert!(hit, "case {i}");
            assert_eq!(bits(&again), bits(&a));
        }
        let n = cases.len() as u64;
        assert_eq!(
            cache.stats(),
            CacheStats {
                hits: n,
                misses: 2 * n,
                corrupt: 2 * n
            }
        );
        // An any-hit byte other than 0/1.
        let (_, akey, aa) = fixture(Query::Any);
        let mut bytes = encode(&akey, &aa).unwrap();
        let at = FIXED_HEADER + akey.encode().len() + 7;
        bytes[at] = 3;
        reseal(&mut bytes);
        assert!(decode(&bytes, &akey, N)
            .err()
            .unwrap()
            .contains("any-hit byte 3"));
    }

    #[test]
    fn store_refuses_mismatched_answers_and_disabled_does_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let cache = RefCache::new(dir.path());
        let (_, key, _) = fixture(Query::Closest);
        assert!(cache.store(&key, &any_answers(N, 3)).is_err());
        assert!(cache.store(&key, &closest_answers(N - 1, 3)).is_err());
        // get_or_compute still answers with what f returned, and stores nothing.
        let (a, hit) = cache.get_or_compute(&key, N, || closest_answers(N - 1, 3));
        assert!(!hit && matches!(a, Answers::Closest(ref h) if h.len() == N - 1));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);

        let off = RefCache::disabled();
        assert!(off.dir().is_none());
        let a = closest_answers(N, 4);
        off.store(&key, &a).unwrap();
        let (_, hit) = off.get_or_compute(&key, N, || copy(&a));
        assert!(!hit);
        assert!(off.load(&key, N).is_none());
        assert_eq!(off.stats().misses, 2);
    }

    #[test]
    fn concurrent_stores_of_one_key_never_corrupt() {
        let dir = tempfile::tempdir().unwrap();
        let cache = RefCache::new(dir.path());
        let (_, key, a) = fixture(Query::Closest);
        let want = bits(&a);
        std::thread::scope(|s| {
            for _ in 0..2 {
                s.spawn(|| {
                    for _ in 0..40 {
                        cache.store(&key, &a).unwrap();
                    }
                });
            }
            s.spawn(|| {
                for _ in 0..200 {
                    if let Some(got) = cache.load(&key, N) {
                        assert_eq!(bits(&got), want);
                    }
                }
            });
        });
        assert_eq!(cache.stats().corrupt, 0);
        assert_eq!(bits(&cache.load(&key, N).unwrap()), want);
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "one entry, no temporary file left");
    }
}
