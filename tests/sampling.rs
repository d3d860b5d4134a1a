//! `robust.sampling`: each generation's K worlds drawn each on its own (the default) or as a
//! Latin hypercube (`stratified`), checked against the definition of one, not against the code.

use std::collections::BTreeSet;

use hyq_gpu::backend::LaneWidth;
use hyq_gpu::run;
use hyq_gpu::task::Task;
use hyq_gpu::task::problem::Problem;
use hyq_gpu::task::robust::{RobustSpec, Sampling, WorldParams, world_seed};

use crate::common::{failure_of, hyq, short_rear, tmpdir};

/// Every range of the built-in rear, K worlds a generation, drawn as `sampling` says.
fn rear_ranges(k: usize, sampling: Sampling) -> RobustSpec {
    let mut r = Task::load("rear").unwrap().robust.unwrap();
    r.scenarios = k;
    r.sampling = sampling;
    r
}

/// Each value a world draws from a range, by name, with the range: the trunk's COM per axis,
/// each link's mass and each joint's noise apart.
fn drawn_values(r: &RobustSpec, w: &WorldParams) -> Vec<(String, f64, [f64; 2])> {
    let mut v = vec![
        ("friction".into(), w.friction, r.friction.unwrap()),
        (
            "stiffness".into(),
            w.contact_stiffness,
            r.contact_stiffness.unwrap(),
        ),
        (
            "damping".into(),
            w.contact_damping,
            r.contact_damping.unwrap(),
        ),
        (
            "trunk mass".into(),
            w.trunk_mass_scale,
            r.trunk_mass_scale.unwrap(),
        ),
        ("effort".into(), w.effort_scale, r.effort_scale.unwrap()),
        ("gains".into(), w.gain_scale, r.gain_scale.unwrap()),
        ("height".into(), w.height_offset, r.height_noise.unwrap()),
        (
            "roll".into(),
            w.roll_offset_deg,
            r.roll_pitch_noise_deg.unwrap(),
        ),
        (
            "pitch".into(),
            w.pitch_offset_deg,
            r.roll_pitch_noise_deg.unwrap(),
        ),
    ];
    for (axis, c) in w.trunk_com_offset.iter().enumerate() {
        v.push((format!("com {axis}"), *c, r.trunk_com_offset.unwrap()));
    }
    for (i, s) in w.link_mass_scale.iter().enumerate() {
        v.push((format!("link {i}"), *s, r.link_mass_scale.unwrap()));
    }
    for (j, n) in w.joint_noise.iter().enumerate() {
        v.push((format!("joint {j}"), *n, r.joint_noise.unwrap()));
    }
    v
}

/// Which of `k` equal strata of `range` `value` lies in.
fn stratum(value: f64, [lo, hi]: [f64; 2], k: usize) -> usize {
    (((value - lo) / (hi - lo) * k as f64).floor() as usize).min(k - 1)
}

#[test]
fn stratified_worlds_meet_every_stratum_of_every_range_exactly_once_a_generation() {
    let sim = Task::load("rear").unwrap().sim;
    for k in [2, 8, 13] {
        let r = rear_ranges(k, Sampling::Stratified);
        for generation in 0..20 {
            let worlds = r.draw_generation(world_seed(3, generation), &sim, 13, 12);
            assert_eq!(worlds.len(), k);
            let values: Vec<_> = worlds.iter().map(|w| drawn_values(&r, w)).collect();
            for slot in 0..values[0].len() {
                let (name, _, range) = &values[0][slot];
                let strata: BTreeSet<usize> = values
                    .iter()
                    .map(|v| {
                        let (_, x, _) = v[slot];
                        assert!(
                            x >= range[0] && x <= range[1],
                            "{name}: {x} out of {range:?}"
                        );
                        stratum(x, *range, k)
                    })
                    .collect();
                assert_eq!(
                    strata.len(),
                    k,
                    "{name}, K = {k}, generation {generation}: {strata:?}"
                );
            }
            // The delay (whole steps 0 to 10, its stratum of [0, 11) floored): the first and
            // the last stratum are met, so the shortest and longest delays are.
            let delays: Vec<usize> = worlds.iter().map(|w| w.delay_steps).collect();
            let lowest_stratum_top = 11.0 / k as f64;
            assert!(
                delays.iter().any(|&d| (d as f64) < lowest_stratum_top),
                "K = {k}: {delays:?}"
            );
            assert!(
                delays
                    .iter()
                    .any(|&d| (d + 1) as f64 > 11.0 - lowest_stratum_top),
                "K = {k}: {delays:?}"
            );
        }
    }
}

#[test]
fn stratified_values_stay_uniform_and_the_strata_are_paired_afresh_each_generation() {
    let sim = Task::load("rear").unwrap().sim;
    let r = rear_ranges(8, Sampling::Stratified);
    let [lo, hi] = r.friction.unwrap();
    let mut within = Vec::new();
    let mut pairs = BTreeSet::new();
    let mut first_world_strata = BTreeSet::new();
    for generation in 0..500 {
        let worlds = r.draw_generation(world_seed(11, generation), &sim, 13, 12);
        for w in &worlds {
            // Where in its stratum each friction lies: uniform on [0, 1).
            let t = (w.friction - lo) / (hi - lo) * 8.0;
            within.push(t - t.floor());
        }
        let f = stratum(worlds[0].friction, [lo, hi], 8);
        let s = stratum(worlds[0].contact_stiffness, r.contact_stiffness.unwrap(), 8);
        pairs.insert((f, s));
        first_world_strata.insert(f);
    }
    let n = within.len() as f64;
    let mean = within.iter().sum::<f64>() / n;
    let var = within.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / n;
    // Uniform on [0, 1): mean 1/2, variance 1/12 (4000 values: standard errors 0.005, 0.001).
    assert!((mean - 0.5).abs() < 0.02, "mean {mean}");
    assert!((var - 1.0 / 12.0).abs() < 0.006, "variance {var}");
    // World 0 meets every stratum over the generations, and friction's stratum does not fix
    // stiffness's: of the 64 pairs, nearly all come up in 500 generations.
    assert_eq!(first_world_strata.len(), 8);
    assert!(pairs.len() >= 60, "{} pairs of 64", pairs.len());
}

#[test]
fn independent_sampling_draws_each_generation_world_as_before() {
    // The default: a task without `sampling` meets the worlds it met before the option existed,
    // so its runs repeat to the rollout.
    let p = Problem::new(&short_rear(None)).unwrap();
    let r = rear_ranges(5, Sampling::Independent);
    assert_eq!(
        Task::load("recover").unwrap().robust.unwrap().sampling,
        Sampling::Independent
    );
    let m = &p.system.model;
    let seed = world_seed(4, 9);
    let drawn = r.draw_generation(seed, &p.task.sim, m.nbody(), m.nq());
    for (i, w) in drawn.iter().enumerate() {
        assert_eq!(*w, r.draw(seed, i, &p.task.sim, m.nbody(), m.nq()));
    }
    // And a stratified generation is what the run builds its worlds from.
    let s = rear_ranges(5, Sampling::Stratified);
    let built = run::generation_worlds(&p, &s, 4, 9, LaneWidth::detect()).unwrap();
    let stratified = s.draw_generation(seed, &p.task.sim, m.nbody(), m.nq());
    let frictions: Vec<f32> = built.iter().map(|w| w.cfg.contact.friction).collect();
    let expected: Vec<f32> = stratified.iter().map(|w| w.friction as f32).collect();
    assert_eq!(frictions, expected);
    assert_ne!(stratified, drawn);
}

#[test]
fn an_unknown_sampling_exits_2_naming_the_field_and_a_written_one_round_trips() {
    let d = tmpdir("sampling-bad");
    let base = short_rear(None).to_toml();
    let file = d.join("task.toml");
    let text =
        format!("{base}\n[robust]\nscenarios = 4\nfriction = [0.6, 1.2]\nsampling = \"sobol\"\n");
    std::fs::write(&file, &text).unwrap();
    let out = d.join("run");
    let (code, err) = failure_of(
        hyq()
            .args(["optimize", "--backend", "cpu", "--task"])
            .arg(&file)
            .arg("--out")
            .arg(&out),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("sampling"), "{err}");
    assert!(
        err.contains(&format!("line {}", text.lines().count())),
        "{err}"
    );
    assert!(!out.exists());
    let good = text.replace("sobol", "stratified");
    let task = Task::from_toml(&good, "task.toml").unwrap();
    assert_eq!(task.robust.as_ref().unwrap().sampling, Sampling::Stratified);
    let again = Task::from_toml(&task.to_toml(), "again.toml").unwrap();
    assert_eq!(again.robust.unwrap().sampling, Sampling::Stratified);
    // Left out, it is not written: the stored task of a run from before stays byte for byte.
    assert!(
        !short_rear(Some(rear_ranges(4, Sampling::Independent)))
            .to_toml()
            .contains("sampling")
    );
}
