//! Timed passes: single thread and all threads, ours interleaved with Embree's denominator, after
//! a warm-up; counters and answers in passes of their own after the timed ones, so counting never
//! slows a timed pass.

use super::schema::{CounterRecord, CounterStat, LazyRecord, ThreadedTrace, Timed, TraceRecord};
use crate::trace::{answers, Answers};
use accel_core::rays::RaySet;
use accel_core::{Counts, DynAccel, LazyStats};
use anyhow::{bail, Context, Result};
use rayon::prelude::*;
use std::time::Instant;

/// Rays per parallel work item of the all-threads passes.
const CHUNK: usize = 256;

/// Trace a ray set once on the current thread (the single-thread timed path).
pub fn run_once(accel: &dyn DynAccel, rays: &RaySet) -> Answers {
    if rays.any_hit {
        let mut o = vec![false; rays.rays.len()];
        accel.occluded_batch(&rays.rays, &mut o);
        Answers::Any(o)
    } else {
        let mut o = vec![None; rays.rays.len()];
        accel.intersect_batch(&rays.rays, &mut o);
        Answers::Closest(o)
    }
}

/// Trace a ray set once over the rayon pool (the all-threads timed path; no progress bar).
pub fn run_par(accel: &dyn DynAccel, rays: &RaySet) -> Answers {
    if rays.any_hit {
        let mut o = vec![false; rays.rays.len()];
        o.par_chunks_mut(CHUNK)
            .zip(rays.rays.par_chunks(CHUNK))
            .for_each(|(o, r)| accel.occluded_batch(r, o));
        Answers::Any(o)
    } else {
        let mut o = vec![None; rays.rays.len()];
        o.par_chunks_mut(CHUNK)
            .zip(rays.rays.par_chunks(CHUNK))
            .for_each(|(o, r)| accel.intersect_batch(r, o));
        Answers::Closest(o)
    }
}

/// Time `f` `repeats` times after one warm-up.
pub fn time_stats(repeats: u32, mut f: impl FnMut()) -> Timed {
    f();
    Timed::of(
        (0..repeats.max(1))
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

/// Interleaved timing of two passes (ours, then Embree's, per repeat) after one warm-up of each.
pub fn time_pair(repeats: u32, mut ours: impl FnMut(), mut theirs: impl FnMut()) -> (Timed, Timed) {
    ours();
    theirs();
    let mut a = Vec::new();
    let mut b = Vec::new();
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        ours();
        a.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        theirs();
        b.push(t.elapsed().as_secs_f64());
    }
    (Timed::of(a), Timed::of(b))
}

/// Per-ray counters over the rayon pool (deterministic: every ray's counts are its own).
pub fn counted(accel: &dyn DynAccel, rays: &RaySet) -> Vec<Counts> {
    let mut counts = vec![Counts::default(); rays.rays.len()];
    counts
        .par_chunks_mut(512)
        .zip(rays.rays.par_chunks(512))
        .for_each(|(c, r)| {
            if rays.any_hit {
                let mut o = vec![false; r.len()];
                accel.occluded_counted(r, &mut o, c);
            } else {
                let mut o = vec![None; r.len()];
                accel.intersect_counted(r, &mut o, c);
            }
        });
    counts
}

/// Mean and p99 of every counter.
pub fn counter_record(c: &[Counts]) -> CounterRecord {
    let stat = |f: fn(&Counts) -> u32| {
        let mut v: Vec<u32> = c.iter().map(f).collect();
        v.sort_unstable();
        let mean = v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64;
        let p99 = if v.is_empty() {
            0
        } else {
            v[((v.len() - 1) as f64 * 0.99).round() as usize]
        };
        CounterStat { mean, p99 }
    };
    CounterRecord {
        nodes: stat(|c| c.nodes),
        leaves: stat(|c| c.leaves),
        prims: stat(|c| c.prims),
        cells: stat(|c| c.cells),
    }
}

/// What one record measured of a structure on a ray set.
pub struct Measured {
    /// The timed passes.
    pub trace: TraceRecord,
    /// The cold pass and lazy statistics, for a lazily built structure.
    pub lazy: Option<LazyRecord>,
    /// See [`super::schema::Record::total_seconds_cold`].
    pub total_seconds_cold: f64,
    /// Per-ray counters (counted after the timed passes).
    pub counters: CounterRecord,
    /// The structure's answers, for the agreement checks (traced after the timed passes).
    pub answers: Answers,
}

/// Time `acc` (built in `build_seconds`; `after_build` is its `lazy_stats()` right after the
/// build) on `rays` against Embree (`embree`), single thread and all threads, then count and
/// collect its answers. A lazily built structure must not have traced a ray since its build: its
/// first pass is timed alone (cold), then come the warm-ups and the interleaved repeats; the
/// counter and answer passes run last, so they change no timed figure.
pub fn measure(
    acc: &dyn DynAccel,
    build_seconds: f64,
    after_build: Option<LazyStats>,
    embree: &dyn DynAccel,
    rays: &RaySet,
    repeats: u32,
    what: &str,
) -> Result<Measured> {
    let cold = match after_build {
        Some(after_build) => {
            if acc.lazy_stats() != Some(after_build) {
                bail!(
                    "{what}: the lazily built structure's lazy_stats() changed between its build \
                     and its record (grown by validate() or by a build shared across records)"
                );
            }
            let t = Instant::now();
            std::hint::black_box(run_once(acc, rays));
            let seconds = t.elapsed().as_secs_f64();
            let after_cold = acc
                .lazy_stats()
                .with_context(|| format!("{what}: lazy_stats() None after a pass"))?;
            Some((after_build, seconds, after_cold))
        }
        None => None,
    };
    let n = rays.rays.len() as f64;
    let (ours, theirs) = time_pair(
        repeats,
        || {
            std::hint::black_box(run_once(acc, rays));
        },
        || {
            std::hint::black_box(run_once(embree, rays));
        },
    );
    let (ours_mt, theirs_mt) = time_pair(
        repeats,
        || {
            std::hint::black_box(run_par(acc, rays));
        },
        || {
            std::hint::black_box(run_par(embree, rays));
        },
    );
    let trace = TraceRecord {
        query: if rays.any_hit { "any" } else { "closest" }.to_string(),
        threads: 1,
        repeats,
        median_seconds: ours.median_seconds,
        min_seconds: ours.min_seconds,
        max_seconds: ours.max_seconds,
        mrays_per_s: n / ours.median_seconds / 1e6,
        embree_median_seconds: theirs.median_seconds,
        embree_min_seconds: theirs.min_seconds,
        embree_max_seconds: theirs.max_seconds,
        time_ratio_to_embree: ours.median_seconds / theirs.median_seconds,
        all_threads: ThreadedTrace {
            threads: rayon::current_num_threads() as u32,
            ours: ours_mt,
            embree: theirs_mt,
            mrays_per_s: n / ours_mt.median_seconds / 1e6,
            time_ratio_to_embree: ours_mt.median_seconds / theirs_mt.median_seconds,
        },
    };
    let counters = counter_record(&counted(acc, rays));
    let answers = answers(acc, rays, what);
    let lazy = match cold {
        Some((after_build, cold_seconds, after_cold)) => Some(LazyRecord {
            cold_seconds,
            after_build,
            after_cold,
            after_all: acc
                .lazy_stats()
                .with_context(|| format!("{what}: lazy_stats() None after the passes"))?,
            nodes_materialised_by_rays: after_cold.nodes.saturating_sub(after_build.nodes),
            build_seconds_in_trace: after_cold.build_seconds_in_trace
                - after_build.build_seconds_in_trace,
        }),
        None => None,
    };
    let total_seconds_cold = build_seconds
        + lazy
            .as_ref()
            .map_or(trace.median_seconds, |l| l.cold_seconds);
    Ok(Measured {
        trace,
        lazy,
        total_seconds_cold,
        counters,
        answers,
    })
}

#[cfg(test)]
mod tests {
    //! The lazy bookkeeping of `measure`, with a stand-in for a lazily built structure: one node
    //! materialised per distinct ray traced, up to a cap.

    use super::*;
    use crate::validate::load_scene;
    use accel_core::rays::RayKind;
    use accel_core::BuildStats;
    use accel_core::{Accel, Counters, Hit, Ray};
    use std::collections::HashSet;
    use std::path::Path;
    use std::sync::Mutex;

    /// Grows one node per distinct ray it traces (its "split"), up to `cap`; never hits.
    struct FakeLazy {
        cap: usize,
        state: Mutex<(HashSet<[u32; 6]>, u64, f64)>,
    }

    impl FakeLazy {
        fn new(cap: usize) -> FakeLazy {
            FakeLazy {
                cap,
                state: Mutex::new((HashSet::new(), 0, 0.0)),
            }
        }
        fn touch(&self, ray: &Ray) {
            let t = Instant::now();
            let key = [ray.org, ray.dir].map(|v| v.to_array().map(f32::to_bits));
            let key = [
                key[0][0], key[0][1], key[0][2], key[1][0], key[1][1], key[1][2],
            ];
            let mut s = self.state.lock().unwrap();
            if s.0.contains(&key) {
                return;
            }
            if s.0.len() >= self.cap {
                s.1 += 1;
                return;
            }
            s.0.insert(key);
            s.2 += t.elapsed().as_secs_f64();
        }
    }

    impl Accel for FakeLazy {
        fn name(&self) -> String {
            "fake_lazy".into()
        }
        fn params(&self) -> serde_json::Value {
            serde_json::Value::Null
        }
        fn intersect<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
            c.node();
            self.touch(ray);
            None
        }
        fn occluded<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
            c.node();
            self.touch(ray);
            false
        }
        fn stats(&self) -> BuildStats {
            BuildStats::default()
        }
        fn validate(&self) -> Result<(), String> {
            Ok(())
        }
        fn lazy_stats(&self) -> Option<LazyStats> {
            let s = self.state.lock().unwrap();
            let splits = s.0.len() as u64;
            Some(LazyStats {
                nodes: 1 + splits,
                references: 0,
                bytes: 0,
                made_in_trace: splits,
                refused_at_cap: s.1,
                build_seconds_in_trace: s.2,
            })
        }
    }

    /// An eagerly built stand-in (no lazy statistics), also standing in for Embree.
    struct NoHits;

    impl Accel for NoHits {
        fn name(&self) -> String {
            "no_hits".into()
        }
        fn params(&self) -> serde_json::Value {
            serde_json::Value::Null
        }
        fn intersect<C: Counters>(&self, _: &Ray, c: &mut C) -> Option<Hit> {
            c.node();
            None
        }
        fn occluded<C: Counters>(&self, _: &Ray, c: &mut C) -> bool {
            c.node();
            false
        }
        fn stats(&self) -> BuildStats {
            BuildStats::default()
        }
        fn validate(&self) -> Result<(), String> {
            Ok(())
        }
    }

    fn rays(count: usize) -> RaySet {
        let (scene, cfg) = load_scene(Path::new("."), "sphere:tris=200").unwrap();
        accel_core::rays::generate_with(RayKind::Random, &scene, count, 1, &NoHits, &cfg).unwrap()
    }

    /// A structure as a record measures it: (structure, build seconds 0.5, lazy stats after build).
    fn built(acc: Box<dyn DynAccel>) -> (Box<dyn DynAccel>, f64, Option<LazyStats>) {
        let after_build = acc.lazy_stats();
        (acc, 0.5, after_build)
    }

    fn measure_built(
        b: &(Box<dyn DynAccel>, f64, Option<LazyStats>),
        rays: &RaySet,
        repeats: u32,
    ) -> Result<Measured> {
        measure(b.0.as_ref(), b.1, b.2, &NoHits, rays, repeats, "fake")
    }

    #[test]
    fn lazy_record_attributes_the_cold_pass() {
        let rays = rays(64);
        let b = built(Box::new(FakeLazy::new(1000)));
        let m = measure_built(&b, &rays, 2).unwrap();
        let l = m.lazy.expect("a lazy structure gets a lazy record");
        assert_eq!(l.after_build.nodes, 1);
        assert_eq!(l.after_cold.nodes, 65, "one node per ray of the cold pass");
        assert_eq!(l.nodes_materialised_by_rays, 64);
        // Warm-up, repeats, counter and answer passes trace the same rays: nothing new.
        assert_eq!(l.after_all, l.after_cold);
        assert!(l.build_seconds_in_trace > 0.0);
        assert_eq!(
            l.build_seconds_in_trace,
            l.after_cold.build_seconds_in_trace - l.after_build.build_seconds_in_trace
        );
        assert!(l.cold_seconds > 0.0);
        assert_eq!(m.total_seconds_cold, 0.5 + l.cold_seconds);
        assert_eq!(m.trace.repeats, 2);
        match m.answers {
            Answers::Closest(a) => assert_eq!(a.len(), 64),
            Answers::Any(_) => panic!("random rays are closest-hit queries"),
        }
    }

    #[test]
    fn lazy_record_counts_refused_splits() {
        let b = built(Box::new(FakeLazy::new(10)));
        let l = measure_built(&b, &rays(64), 1).unwrap().lazy.unwrap();
        assert_eq!(l.nodes_materialised_by_rays, 10);
        assert_eq!(l.after_cold.refused_at_cap, 54);
        assert!(l.after_all.refused_at_cap > l.after_cold.refused_at_cap);
    }

    #[test]
    fn a_lazy_build_serves_one_record_only() {
        let b = built(Box::new(FakeLazy::new(1000)));
        measure_built(&b, &rays(64), 1).unwrap();
        // A second ray set on the same build would find the tree grown: refused.
        let e = measure_built(&b, &rays(256), 1).err().unwrap();
        assert!(e.to_string().contains("between its build"), "{e}");
        // A fresh build for it (what `main` does per record) measures its own rays.
        let fresh = built(Box::new(FakeLazy::new(1000)));
        let l = measure_built(&fresh, &rays(256), 1).unwrap().lazy.unwrap();
        assert_eq!(l.nodes_materialised_by_rays, 256);
    }

    #[test]
    fn eager_total_is_build_plus_warm_median() {
        let b = built(Box::new(NoHits));
        let m = measure_built(&b, &rays(64), 3).unwrap();
        assert!(m.lazy.is_none());
        assert_eq!(m.total_seconds_cold, 0.5 + m.trace.median_seconds);
    }
}
