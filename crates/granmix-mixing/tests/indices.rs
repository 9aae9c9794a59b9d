//! The indices on synthetic beds whose answer is known: segregated layers, random mixtures,
//! shuffled particle order, a bed with a known segregation scale, sampled discharges.

use glam::DVec3;
use granmix_mixing::convergence::cell_size_study;
use granmix_mixing::degree::{mixing_degree, mixing_degree_map, RandomExpectation};
use granmix_mixing::grid::{AnalysisGrid, CellCounts, PAPER_CELL};
use granmix_mixing::lacey::{lacey, Basis};
use granmix_mixing::sampling::{virtual_sampling, Discharged, SamplingPlan};
use granmix_mixing::{Bed, SpeciesMass};
use proptest::prelude::*;

struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n` particles uniformly in a 0.1 × 0.1 × 0.08 m box (10 × 10 × 10 paper cells).
fn box_bed(n: usize, seed: u64, tracer: impl Fn(DVec3, &mut Rng) -> bool) -> (Vec<DVec3>, Vec<bool>, Vec<f64>) {
    let mut r = Rng(seed);
    let mut x = Vec::with_capacity(n);
    let mut t = Vec::with_capacity(n);
    for _ in 0..n {
        let p = DVec3::new(0.1 * r.uniform(), 0.1 * r.uniform(), 0.08 * r.uniform());
        t.push(tracer(p, &mut r));
        x.push(p);
    }
    let mass = t.iter().map(|&t| if t { 1.0e-6 } else { 3.0e-6 }).collect();
    (x, t, mass)
}

fn masses() -> (SpeciesMass, SpeciesMass) {
    (SpeciesMass::uniform(1.0e-6), SpeciesMass::uniform(3.0e-6))
}

#[test]
fn segregated_layers_score_zero() {
    // Tracer below z = 0.04 m, on a cell boundary (5 cells of 8 mm): every cell is pure.
    let (x, t, m) = box_bed(100_000, 1, |p, _| p.z < 0.04);
    let counts = CellCounts::bin(
        &AnalysisGrid::covering(DVec3::ZERO, DVec3::new(0.0999, 0.0999, 0.0799), PAPER_CELL),
        &Bed { position: &x, mass: &m, tracer: &t },
    );
    let d = mixing_degree(&counts, 10).unwrap();
    assert_eq!(d.mean, 0.0);
    assert_eq!(d.cells, 1000);
    assert!(mixing_degree_map(&counts, 10).unwrap().iter().all(|&v| v == 0.0));
    for basis in [Basis::Number, Basis::Mass] {
        let l = lacey(&counts, 10, basis, masses()).unwrap();
        assert!(l.index.abs() < 1e-12, "{basis:?}: {l:?}");
    }
}

#[test]
fn random_mixture_scores_its_expectation_and_lacey_one() {
    // 10 % tracer, about 50 particles per cell: the raw index sits near 0.81 (reference table
    // C.4), the normalised one near 1, Lacey near 1.
    let mut means = Vec::new();
    let mut normalised = Vec::new();
    let mut laceys = Vec::new();
    for seed in 1..=20 {
        let (x, t, m) = box_bed(50_000, seed, |_, r| r.uniform() < 0.1);
        let grid = AnalysisGrid::covering(DVec3::ZERO, DVec3::new(0.0999, 0.0999, 0.0799), PAPER_CELL);
        let counts = CellCounts::bin(&grid, &Bed { position: &x, mass: &m, tracer: &t });
        let d = mixing_degree(&counts, 1).unwrap();
        means.push(d.mean - d.random);
        normalised.push(d.normalised);
        laceys.push(lacey(&counts, 1, Basis::Number, masses()).unwrap().index);
        // Table C.4 gives 0.81 for exactly 50 per cell; Poisson-spread populations lower it a little.
        assert!(d.random > 0.79 && d.random < 0.815, "{d:?}");
        let lm = lacey(&counts, 1, Basis::Mass, masses()).unwrap();
        assert!((lm.index - 1.0).abs() < 0.1, "{lm:?}");
    }
    let avg = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    // Standard error of one mean over 1000 cells is about 0.003; of the 20-run average 0.0007.
    assert!(avg(&means).abs() < 0.003, "mean - expectation = {}", avg(&means));
    assert!((avg(&normalised) - 1.0).abs() < 0.004, "{}", avg(&normalised));
    assert!((avg(&laceys) - 1.0).abs() < 0.02, "{}", avg(&laceys));
}

#[test]
fn expectation_matches_a_monte_carlo_of_random_cells() {
    let mut r = Rng(7);
    for (p, n) in [(0.5, 20u32), (0.1, 10), (0.01, 100), (0.3, 3)] {
        let mut e = RandomExpectation::new(p);
        let cells = 100_000;
        let mut sum = 0.0;
        for _ in 0..cells {
            let k = (0..n).filter(|_| r.uniform() < p).count() as u32;
            sum += granmix_mixing::degree::cell_value(k, n, p);
        }
        let mc = sum / cells as f64;
        assert!((mc - e.get(n)).abs() < 0.005, "P {p}, n {n}: Monte Carlo {mc} vs exact {}", e.get(n));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]
    #[test]
    fn indices_do_not_depend_on_particle_order(seed in 1u64..1000, rot in 0usize..5000) {
        let (mut x, mut t, mut m) = box_bed(5000, seed, |p, r| r.uniform() < 0.2 + p.x);
        let grid = AnalysisGrid::around(&x, PAPER_CELL);
        let a = CellCounts::bin(&grid, &Bed { position: &x, mass: &m, tracer: &t });
        // A fixed permutation: rotate and reverse.
        x.rotate_left(rot); t.rotate_left(rot); m.rotate_left(rot);
        x.reverse(); t.reverse(); m.reverse();
        let b = CellCounts::bin(&grid, &Bed { position: &x, mass: &m, tracer: &t });
        prop_assert_eq!(&a.tracer, &b.tracer);
        // Against an independent count: each cell's bounds tested for every particle.
        let g = a.grid.unwrap();
        for c in (0..g.len()).step_by(7) {
            let lo = g.origin + DVec3::from_array(g.coords(c).map(|v| v as f64)) * g.cell;
            let hi = lo + g.cell;
            let inside = |p: &DVec3| p.cmpge(lo).all() && p.cmplt(hi).all();
            let n_t = x.iter().zip(&t).filter(|(p, &tt)| tt && inside(p)).count() as u32;
            let n_o = x.iter().zip(&t).filter(|(p, &tt)| !tt && inside(p)).count() as u32;
            prop_assert_eq!((a.tracer[c], a.other[c]), (n_t, n_o));
        }
        prop_assert_eq!(&a.other, &b.other);
        prop_assert_eq!(mixing_degree(&a, 5), mixing_degree(&b, 5));
        let (la, lb) = (lacey(&a, 5, Basis::Mass, masses()).unwrap(), lacey(&b, 5, Basis::Mass, masses()).unwrap());
        prop_assert!((la.index - lb.index).abs() < 1e-12);
    }
}

#[test]
fn cell_size_study_finds_the_plateau_of_a_striped_bed() {
    // Vertical stripes 20 mm wide along x, alternating pure tracer / pure excipient, with many
    // particles per cell: cells wider than the stripes average the segregation away; from the
    // stripe width down, every cell is pure and the value stays at its plateau (0). Sizes with
    // fewer than 50 used cells (here 40 and 30 mm) do not count.
    let (x, t, m) = box_bed(400_000, 3, |p, _| ((p.x / 0.02).floor() as i64) % 2 == 0);
    let bed = Bed { position: &x, mass: &m, tracer: &t };
    let scales = [4.0, 3.0, 2.0, 1.0, 0.5];
    let study = cell_size_study(&bed, DVec3::new(0.01, 0.01, 0.01), &scales, 10, 0.02);
    let values: Vec<f64> = study.points.iter().map(|p| p.degree.unwrap().normalised).collect();
    assert!(values[0] > 0.3 && values[1] > 0.3, "{values:?}");
    let k = study.chosen.expect("plateau");
    assert_eq!(study.points[k].cell.x, 0.02, "{values:?}");
    assert!(values[k..].iter().all(|v| v.abs() < 1e-12));
}

#[test]
fn cell_size_study_of_a_random_mixture_plateaus_at_once() {
    let (x, t, m) = box_bed(200_000, 5, |_, r| r.uniform() < 0.1);
    let bed = Bed { position: &x, mass: &m, tracer: &t };
    let study = cell_size_study(&bed, PAPER_CELL, &[2.0, 1.5, 1.0, 0.75], 10, 0.02);
    assert_eq!(study.chosen, Some(0), "{study:?}");
    // The raw values fall as cells shrink; the normalised ones stay near 1.
    let raw: Vec<f64> = study.points.iter().map(|p| p.degree.unwrap().mean).collect();
    assert!(raw.windows(2).all(|w| w[0] > w[1]), "{raw:?}");
}

fn stream(n: usize, seed: u64, tracer: impl Fn(usize, &mut Rng) -> bool) -> Vec<Discharged> {
    let mut r = Rng(seed);
    (0..n).map(|i| Discharged { time: i as f64 * 1e-3, mass: 1e-4, tracer: tracer(i, &mut r) }).collect()
}

#[test]
fn sampling_a_random_stream_gives_the_binomial_rsd() {
    // Parcels of 0.1 g, samples of 20 g: 200 parcels, p = 0.1, binomial RSD
    // sqrt(0.9 / (0.1 · 200)) = 21.2 %.
    let plan = SamplingPlan { samples: 10, sample_mass: Some(0.02) };
    let real = (SpeciesMass::uniform(1e-10), SpeciesMass::uniform(1e-10));
    let mut var_ratio = 0.0;
    let runs = 200;
    for seed in 1..=runs {
        let s = stream(20_000, seed, |_, r| r.uniform() < 0.1);
        let res = virtual_sampling(&s, &plan, real).unwrap();
        assert_eq!(res.samples.len(), 10);
        assert!(res.samples.iter().all(|x| x.parcels == 200));
        // Relative to the sample mean, which itself scatters by about 7 % here.
        assert!((res.floor_rsd_simulated - 0.212).abs() < 0.05, "{}", res.floor_rsd_simulated);
        var_ratio += (res.std_dev / res.mean).powi(2) / res.floor_rsd_simulated.powi(2);
        // Real particles of 0.1 µg make a 20 g sample of 2e8 particles: floor 0.02 %.
        assert!(res.floor_rsd_real < 3e-4);
        assert_eq!(res.short_samples, 0);
    }
    // E[s²] = σ²: the averaged ratio of variances is 1 within its sampling error (~3 %).
    let r = var_ratio / runs as f64;
    assert!((r - 1.0).abs() < 0.1, "{r}");
}

#[test]
fn sampling_a_segregated_stream_gives_a_large_rsd() {
    // The tracer leaves in the last 20 % of the discharge only.
    let plan = SamplingPlan { samples: 10, sample_mass: Some(0.02) };
    let s = stream(20_000, 1, |i, r| i >= 16_000 && r.uniform() < 0.5);
    let real = (SpeciesMass::uniform(1e-10), SpeciesMass::uniform(1e-10));
    let res = virtual_sampling(&s, &plan, real).unwrap();
    assert!(res.rsd > 1.5, "{res:?}");
    assert!(res.excess_rsd > 1.4);
    let early: Vec<f64> = res.samples[..8].iter().map(|x| x.tracer_fraction).collect();
    assert!(early.iter().all(|&v| v == 0.0));
    // Whole fractions instead of 20 g samples.
    let whole = virtual_sampling(&s, &SamplingPlan { samples: 10, sample_mass: None }, real).unwrap();
    assert!(whole.samples.iter().all(|x| x.parcels == 2000), "{:?}", whole.samples);
}

#[test]
fn samples_come_from_the_middle_of_each_tenth_and_the_floor_follows_the_parcel_masses() {
    // Each tenth (2000 parcels) holds no tracer in its first half and only tracer in its second:
    // a 200-parcel sample from the middle straddles the change and is exactly half tracer; one
    // from the start of the tenth would hold none.
    let s: Vec<Discharged> =
        (0..20_000).map(|i| Discharged { time: i as f64 * 1e-3, mass: 1e-4, tracer: i % 2000 >= 1000 }).collect();
    let plan = SamplingPlan { samples: 10, sample_mass: Some(0.02) };
    let real = (SpeciesMass::uniform(1e-10), SpeciesMass::uniform(1e-10));
    let res = virtual_sampling(&s, &plan, real).unwrap();
    for (k, x) in res.samples.iter().enumerate() {
        assert_eq!(x.parcels, 200);
        assert!((x.tracer_fraction - 0.5).abs() < 1e-12, "sample {k}: {}", x.tracer_fraction);
        assert!((x.time - (k as f64 * 2.0 + 0.9)).abs() < 1e-9, "sample {k} starts at {}", x.time);
    }
    assert!(res.rsd < 1e-12);
    // Unequal parcels: tracer 1 mg, excipient 4 mg, random; the Stange floor for 0.5 g samples.
    let mut r = Rng(11);
    let mut ratio = 0.0;
    let runs = 200;
    for _ in 0..runs {
        let s: Vec<Discharged> = (0..30_000)
            .map(|i| {
                let tracer = r.uniform() < 0.3;
                Discharged { time: i as f64, mass: if tracer { 1e-6 } else { 4e-6 }, tracer }
            })
            .collect();
        let res = virtual_sampling(&s, &SamplingPlan { samples: 10, sample_mass: Some(5e-4) }, real).unwrap();
        ratio += (res.std_dev / res.mean).powi(2) / res.floor_rsd_simulated.powi(2);
    }
    // The sample variance matches the Stange variance of the parcel masses (with the masses
    // swapped in the formula it would be off by a factor of about 2.6).
    let ratio = ratio / runs as f64;
    assert!((ratio - 1.0).abs() < 0.12, "{ratio}");
}
