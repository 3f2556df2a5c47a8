//! The network's mechanics with seeded random weights: budgets, loading and its typed errors,
//! determinism, and finite outputs on hostile inputs. (No trained model yet: not accuracy.)

#[path = "network_support.rs"]
mod network_support;

use network_support::seeded_weights;
use pvtrack_geometry::Point;
use pvtrack_nn::{Weights, WeightsError};
use pvtrack_tracker::config::*;
use pvtrack_tracker::network::{
    for_each_tensor, macs_per_frame, parameter_count, tensor_count, BranchInput, ModelConfig,
    Network, NetworkArena, NetworkError, Proposal, Stages, NO_CELL,
};

fn open(bytes: &[u8]) -> Result<Weights<'_, ModelConfig>, WeightsError> {
    Weights::open(bytes)
}

/// A tiny xorshift so inputs are reproducible.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

struct Inputs {
    search: Vec<Point>,
    search_cells: Vec<u16>,
    search_image: Vec<f32>,
    template: Vec<Point>,
    template_cells: Vec<u16>,
    template_image: Vec<f32>,
}

fn inputs(seed: u64) -> Inputs {
    let mut rng = Rng(seed | 1);
    let mut cloud = |n: usize, extent: f32| -> Vec<Point> {
        (0..n)
            .map(|_| {
                let mut c = || (rng.next() - 0.5) * extent;
                Point::new(c(), c(), c(), 0.5)
            })
            .collect()
    };
    let search = cloud(NET_SEARCH_POINTS, 3.0);
    let template = cloud(NET_TEMPLATE_POINTS, 1.0);
    let mut rng = Rng(seed.wrapping_mul(31) | 1);
    let mut cells = |n: usize, m: usize| -> Vec<u16> {
        (0..n)
            .map(|_| {
                let r = rng.next();
                if r < 0.2 {
                    NO_CELL
                } else {
                    ((r * m as f32) as usize).min(m - 1) as u16
                }
            })
            .collect()
    };
    let search_cells = cells(NET_SEARCH_POINTS, SEARCH_TOKENS);
    let template_cells = cells(NET_TEMPLATE_POINTS, TEMPLATE_TOKENS);
    let mut image = |side: usize| -> Vec<f32> {
        (0..side * side * 3)
            .map(|_| (rng.next() - 0.5) * 4.0)
            .collect()
    };
    Inputs {
        search_image: image(SEARCH_IMAGE_SIDE),
        template_image: image(TEMPLATE_IMAGE_SIDE),
        search,
        search_cells,
        template,
        template_cells,
    }
}

fn run(
    network: &Network<'_>,
    arena: &mut NetworkArena,
    x: &Inputs,
    with_image: bool,
    stages: Stages,
) -> [Proposal; PROPOSALS] {
    let search = BranchInput {
        points: &x.search,
        cells: &x.search_cells,
        image: with_image.then_some(&x.search_image[..]),
    };
    let template = BranchInput {
        points: &x.template,
        cells: &x.template_cells,
        image: with_image.then_some(&x.template_image[..]),
    };
    network
        .forward(&search, &template, stages, arena)
        .expect("forward runs within the arena")
}

fn assert_finite(proposals: &[Proposal]) {
    for p in proposals {
        assert!(p.center.iter().all(|v| v.is_finite()), "{p:?}");
        assert!(p.yaw.is_finite() && (0.0..=1.0).contains(&p.score), "{p:?}");
    }
}

#[test]
fn budgets_hold() {
    let macs = macs_per_frame();
    let params = parameter_count();
    println!(
        "MACs per frame {macs}, parameters {params}, tensors {}",
        tensor_count()
    );
    assert!(macs <= MAX_MACS_PER_FRAME, "{macs} MACs");
    assert!(params <= MAX_PARAMETERS, "{params} parameters");
    assert!(params * 4 <= 1_200 * 1024);
    assert!(core::mem::size_of::<NetworkArena>() <= 384 * 1024);
    let mut counted = 0;
    for_each_tensor(|_, shape| counted += shape.checked_len().unwrap());
    assert_eq!(counted, params, "the count agrees with the tensor list");
}

#[test]
fn tensor_names_are_unique_and_dotted() {
    let mut names = Vec::new();
    for_each_tensor(|name, _| names.push(name.to_owned()));
    assert_eq!(names.len(), tensor_count());
    let mut sorted = names.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(sorted.len(), names.len(), "duplicate tensor names");
    assert!(names.iter().all(|n| n.contains('.') && n.len() < 48));
    assert!(names.contains(&"spvt.2.ca.ffn_out.weight".to_owned()));
}

#[test]
fn loads_seeded_weights() {
    let (buf, len) = seeded_weights(1);
    let weights = open(&buf.0[..len]).unwrap();
    assert_eq!(*weights.config(), ModelConfig::COMPILED);
    assert_eq!(weights.entries().len(), tensor_count());
    Network::load(&weights).unwrap();
}

/// Rewrites the trailing CRC after a patch.
fn reseal(bytes: &mut [u8]) {
    let n = bytes.len() - 4;
    let crc = pvtrack_nn::crc32::crc32(&bytes[..n]);
    bytes[n..].copy_from_slice(&crc.to_le_bytes());
}

fn find(bytes: &[u8], needle: &[u8]) -> usize {
    bytes
        .windows(needle.len())
        .position(|w| w == needle)
        .expect("needle in header")
}

#[test]
fn wrong_shape_is_a_typed_error() {
    let (mut buf, len) = seeded_weights(2);
    let bytes = &mut buf.0[..len];
    // "fusion.empty.weight" is [1, 24]: postcard writes the rank, then the dims as varints.
    let at = find(bytes, b"fusion.empty.weight") + "fusion.empty.weight".len();
    assert_eq!(&bytes[at..at + 3], &[2, 1, FUSED_POINT_CHANNELS as u8]);
    bytes[at + 2] -= 1;
    reseal(bytes);
    let weights = open(bytes).unwrap();
    match Network::load(&weights) {
        Err(NetworkError::Weights(WeightsError::ShapeMismatch { name, .. })) => {
            assert_eq!(name.as_str(), "fusion.empty.weight")
        }
        other => panic!("expected a shape mismatch, got {:?}", other.err()),
    }
}

#[test]
fn missing_tensor_is_a_typed_error() {
    let (mut buf, len) = seeded_weights(3);
    let bytes = &mut buf.0[..len];
    let at = find(bytes, b"hpn.seed.1.bias");
    bytes[at + 4] = b'z'; // "hpn.zeed.1.bias"
    reseal(bytes);
    let weights = open(bytes).unwrap();
    match Network::load(&weights) {
        Err(NetworkError::Weights(WeightsError::MissingTensor { name })) => {
            assert_eq!(name.as_str(), "hpn.seed.1.bias")
        }
        other => panic!("expected a missing tensor, got {:?}", other.err()),
    }
}

#[test]
fn other_config_and_corruption_are_refused() {
    let (mut buf, len) = seeded_weights(4);
    let bytes = &mut buf.0[..len];
    bytes[len / 2] ^= 0x40;
    assert!(matches!(open(bytes), Err(WeightsError::BadCrc { .. })));
    bytes[len / 2] ^= 0x40;
    // The header starts with the config, whose first field is the revision (1).
    assert_eq!(bytes[12], 1);
    bytes[12] = 2;
    reseal(bytes);
    let weights = open(bytes).unwrap();
    assert_eq!(
        Network::load(&weights).err(),
        Some(NetworkError::ConfigMismatch)
    );
}

#[test]
fn forward_is_deterministic_and_finite() {
    let (buf, len) = seeded_weights(5);
    let weights = open(&buf.0[..len]).unwrap();
    let network = Network::load(&weights).unwrap();
    let mut arena = Box::new(NetworkArena::new());
    let x = inputs(7);
    for with_image in [true, false] {
        let a = run(&network, &mut arena, &x, with_image, Stages::ALL);
        let b = run(&network, &mut arena, &x, with_image, Stages::ALL);
        assert_finite(&a);
        let bits = |p: &[Proposal]| -> Vec<u32> {
            p.iter()
                .flat_map(|p| p.center.into_iter().chain([p.yaw, p.score]))
                .map(f32::to_bits)
                .collect()
        };
        assert_eq!(bits(&a), bits(&b), "bit-identical twice");
        assert!(a.iter().any(|p| p.score > 0.0));
    }
    // The image changes the answer: the video branch is really wired in.
    let with = run(&network, &mut arena, &x, true, Stages::ALL);
    let without = run(&network, &mut arena, &x, false, Stages::ALL);
    assert_ne!(with, without);
}

#[test]
fn ablated_stages_run_and_differ() {
    let (buf, len) = seeded_weights(6);
    let weights = open(&buf.0[..len]).unwrap();
    let network = Network::load(&weights).unwrap();
    let mut arena = Box::new(NetworkArena::new());
    let x = inputs(8);
    let full = run(&network, &mut arena, &x, true, Stages::ALL);
    for stages in [
        Stages {
            points: false,
            spvt: true,
        },
        Stages {
            points: true,
            spvt: false,
        },
        Stages {
            points: false,
            spvt: false,
        },
    ] {
        let p = run(&network, &mut arena, &x, true, stages);
        assert_finite(&p);
        assert_ne!(p, full, "{stages:?} changes the answer");
    }
}

#[test]
fn empty_and_nan_inputs_give_no_votes() {
    let (buf, len) = seeded_weights(9);
    let weights = open(&buf.0[..len]).unwrap();
    let network = Network::load(&weights).unwrap();
    let mut arena = Box::new(NetworkArena::new());
    let mut x = inputs(10);
    // What the tracker passes for an empty region: zeros, no cell.
    x.search.fill(Point::default());
    x.search_cells.fill(NO_CELL);
    let p = run(&network, &mut arena, &x, false, Stages::ALL);
    assert_finite(&p);
    assert!(p.iter().all(|p| p.score == 0.0), "no points, no response");

    // NaN points with cells: skipped by FPS/kNN/PVAF, never NaN out.
    let mut x = inputs(11);
    for (i, p) in x.search.iter_mut().enumerate() {
        if i % 3 != 0 {
            *p = Point::new(f32::NAN, 0.0, f32::NAN, 0.0);
        }
    }
    let p = run(&network, &mut arena, &x, true, Stages::ALL);
    assert_finite(&p);
}

#[test]
fn wrong_input_lengths_are_refused() {
    let (buf, len) = seeded_weights(12);
    let weights = open(&buf.0[..len]).unwrap();
    let network = Network::load(&weights).unwrap();
    let mut arena = Box::new(NetworkArena::new());
    let x = inputs(13);
    let short = BranchInput {
        points: &x.search[..100],
        cells: &x.search_cells[..100],
        image: None,
    };
    let template = BranchInput {
        points: &x.template,
        cells: &x.template_cells,
        image: Some(&x.template_image[..10]),
    };
    assert_eq!(
        network
            .forward(&short, &template, Stages::ALL, &mut arena)
            .err(),
        Some(NetworkError::InputLength)
    );
}

#[test]
fn activations_fit_well_within_the_arena() {
    let (buf, len) = seeded_weights(14);
    let weights = open(&buf.0[..len]).unwrap();
    let network = Network::load(&weights).unwrap();
    let x = inputs(15);
    let search = BranchInput {
        points: &x.search,
        cells: &x.search_cells,
        image: Some(&x.search_image),
    };
    let template = BranchInput {
        points: &x.template,
        cells: &x.template_cells,
        image: Some(&x.template_image),
    };
    // 60 Ki floats (240 KiB) suffice for the whole forward pass...
    let mut enough = Box::new(pvtrack_nn::Arena::<{ 60 * 1024 }>::new());
    let mut full = Box::new(NetworkArena::new());
    let a = network
        .forward(&search, &template, Stages::ALL, &mut enough)
        .unwrap();
    let b = network
        .forward(&search, &template, Stages::ALL, &mut full)
        .unwrap();
    assert_eq!(a, b, "the arena's size does not change the answer");
    // ...48 Ki do not, and that is a typed error, not a panic.
    let mut small = Box::new(pvtrack_nn::Arena::<{ 48 * 1024 }>::new());
    let err = network.forward(&search, &template, Stages::ALL, &mut small);
    assert!(matches!(
        err,
        Err(NetworkError::Nn(pvtrack_nn::NnError::ArenaExhausted { .. }))
    ));
}
