//! The candle network against the no_std `Network`: one container of seeded random weights
//! (`random_init`) loaded into both, inputs prepared as `PvTracker` prepares them (a synthetic
//! scene without a camera, and the real KITTI object frame 000000 with its pedestrian through
//! the camera), the full forward in both. Proposals must agree within 1e-4 (relative above 1);
//! per-stage references built from the same `pvtrack-nn` kernels (and checked to reproduce
//! `Network::forward`'s proposals) say where a mismatch starts.

#[path = "mirror_stages.rs"]
mod mirror_stages;
#[path = "mirror_support.rs"]
mod mirror_support;

use mirror_support::*;
use pvtrack_tracker::network::{
    container_len, largest_tensor, quantize_container, Network, NetworkArena, Stages,
};
use pvtrack_train::network::CandleNetwork;
use pvtrack_train::weights_file::AlignedBytes;

/// The whole forward in both, every stage compared.
fn check_all(name: &str, inputs: &Inputs, stages: Stages) {
    for seed in [42, 1] {
        check_seed(&format!("{name}, seed {seed}"), seed, inputs, stages);
    }
}

fn check_seed(name: &str, seed: u64, inputs: &Inputs, stages: Stages) {
    let weights = SeededWeights::new(seed);
    let opened = weights.weights();
    let network = Network::load(&opened).unwrap();
    let mut arena = Box::new(NetworkArena::new());
    let (search, template) = (inputs.search.input(), inputs.template.input());
    let reference = network
        .forward(&search, &template, stages, &mut *arena)
        .unwrap();
    let out = weights
        .candle()
        .forward(&search, &template, stages)
        .unwrap();
    let mut report = Report::new(name);
    for (stage, candle, reference) in
        mirror_stages::compare_stages(&opened, &search, &template, &out, stages)
    {
        report.stage(&stage, &candle, &reference);
    }
    report.stage(
        "proposals (centre xyz, yaw, score) vs Network::forward",
        &proposal_values(&out.proposals().unwrap()),
        &proposal_values(&reference),
    );
    assert!(
        reference.iter().any(|p| p.score > 0.0),
        "{name}: the scene must produce scored proposals"
    );
    report.finish();
}

#[test]
fn synthetic_scene_without_camera_matches() {
    let scene = synthetic_scene();
    let inputs = prepare(&scene);
    assert!(inputs.search.image.is_none() && inputs.template.image.is_none());
    check_all("synthetic", &inputs, Stages::ALL);
}

#[test]
fn kitti_frame_through_the_camera_matches() {
    let Some(scene) = kitti_scene() else { return };
    let inputs = prepare(&scene);
    assert!(
        inputs.search.image.is_some() && inputs.template.image.is_some(),
        "the KITTI pedestrian is in the camera's view"
    );
    check_all("kitti", &inputs, Stages::ALL);
}

#[test]
fn ablated_stages_match() {
    let Some(scene) = kitti_scene() else { return };
    let inputs = prepare(&scene);
    for (name, stages) in [
        (
            "kitti, no SPVT",
            Stages {
                points: true,
                spvt: false,
            },
        ),
        (
            "kitti, no points",
            Stages {
                points: false,
                spvt: true,
            },
        ),
    ] {
        check_all(name, &inputs, stages);
    }
}

#[test]
fn container_round_trips_through_the_candle_parameters() {
    let weights = SeededWeights::new(7);
    let net = weights.candle();
    let exported = net.parameters().to_container().unwrap();
    assert_eq!(
        exported, weights.bytes,
        "export reproduces the container byte for byte"
    );
    let random = pvtrack_train::network::Parameters::random(7).unwrap();
    assert_eq!(
        random.to_container().unwrap(),
        weights.bytes,
        "Parameters::random = random_init"
    );
    let mut broken = weights.bytes.clone();
    broken[20] ^= 0xff;
    assert!(pvtrack_train::network::CandleNetwork::from_container(&broken).is_err());
}

#[test]
fn a_changed_weight_is_found_at_its_stage() {
    let Some(scene) = kitti_scene() else { return };
    let inputs = prepare(&scene);
    let weights = SeededWeights::new(42);
    let parameters = weights.candle().parameters().clone();
    let (_, var) = parameters
        .named()
        .iter()
        .find(|(name, _)| name == "spvt.1.ca.norm_ffn.beta")
        .unwrap();
    var.set(&(var.as_tensor() + 0.01).unwrap()).unwrap();
    let net = pvtrack_train::network::CandleNetwork::new(parameters).unwrap();
    let (search, template) = (inputs.search.input(), inputs.template.input());
    let out = net.forward(&search, &template, Stages::ALL).unwrap();
    let stages =
        mirror_stages::compare_stages(&weights.weights(), &search, &template, &out, Stages::ALL);
    let first = stages
        .iter()
        .find(|(_, candle, reference)| max_error(candle, reference) > TOLERANCE)
        .map(|(stage, _, _)| stage.as_str());
    assert_eq!(first, Some("SPVT layer 1 search"));
}

#[test]
fn inputs_cover_the_token_grids() {
    let mut scenes = vec![("synthetic", synthetic_scene())];
    scenes.extend(kitti_scene().map(|s| ("kitti", s)));
    for (name, scene) in scenes {
        let inputs = prepare(&scene);
        for (branch, b, tokens) in [
            ("search", &inputs.search, 64),
            ("template", &inputs.template, 16),
        ] {
            let mut cells: Vec<u16> = b
                .cells
                .iter()
                .copied()
                .filter(|&c| c != pvtrack_tracker::network::NO_CELL)
                .collect();
            cells.sort_unstable();
            cells.dedup();
            assert!(
                cells.len() * 4 >= tokens,
                "{name} {branch}: only {} of {tokens} cells hold points",
                cells.len()
            );
        }
    }
}

#[test]
fn gradients_reach_every_parameter_the_inputs_use() {
    let Some(scene) = kitti_scene() else { return };
    let inputs = prepare(&scene);
    let net = SeededWeights::new(3).candle();
    let out = net
        .forward(
            &inputs.search.input(),
            &inputs.template.input(),
            Stages::ALL,
        )
        .unwrap();
    let loss = (out.hpn.scores.sum_all().unwrap()
        + out.hpn.seed_scores.sum_all().unwrap()
        + out.hpn.centres.sqr().unwrap().sum_all().unwrap()
        + out.hpn.yaw.sum_all().unwrap())
    .unwrap();
    let grads = loss.backward().unwrap();
    // Both crops come from the camera, so the "no image" flag is the one unused parameter.
    let mut missing = Vec::new();
    for (name, var) in net.parameters().named() {
        let norm = grads.get(var.as_tensor()).map(|g| {
            g.sqr()
                .unwrap()
                .sum_all()
                .unwrap()
                .to_scalar::<f32>()
                .unwrap()
        });
        if !norm.is_some_and(|n| n > 0.0 && n.is_finite()) {
            missing.push(name.as_str());
        }
    }
    assert_eq!(missing, ["fusion.no_image.weight"]);
}

#[test]
fn an_int8_container_matches_through_its_dequantized_weights() {
    let inputs = prepare(&synthetic_scene());
    let seeded = SeededWeights::new(42);
    let float = seeded.weights();
    let mut bytes = vec![0u8; container_len()];
    let mut scratch = vec![0.0; largest_tensor()];
    let len = quantize_container(&float, |_| false, &mut scratch, &mut bytes).unwrap();
    bytes.truncate(len);
    let aligned = AlignedBytes::new(&bytes);
    let int8 = pvtrack_nn::Weights::open(aligned.as_bytes()).unwrap();
    let network = Network::load(&int8).unwrap();
    let (search, template) = (inputs.search.input(), inputs.template.input());
    let mut arena = Box::new(NetworkArena::new());
    let reference = network
        .forward(&search, &template, Stages::ALL, &mut *arena)
        .unwrap();
    let out = CandleNetwork::from_container(&bytes)
        .unwrap()
        .forward(&search, &template, Stages::ALL)
        .unwrap();
    let mut report = Report::new("int8 synthetic");
    report.stage(
        "proposals vs Network::forward",
        &proposal_values(&out.proposals().unwrap()),
        &proposal_values(&reference),
    );
    assert!(reference.iter().any(|p| p.score > 0.0));
    report.finish();
}
