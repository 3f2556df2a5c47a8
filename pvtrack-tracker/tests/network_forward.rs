//! The network's mechanics with seeded random weights: budgets, loading and its typed errors,
//! determinism, and finite outputs on hostile inputs. (No trained model yet: not accuracy.)

#[path = "network_support.rs"]
mod network_support;

use network_support::seeded_weights;
use pvtrack_geometry::Point;
use pvtrack_nn::weights::Dtype;
use pvtrack_nn::{Weights, WeightsError};
use pvtrack_tracker::config::*;
use pvtrack_tracker::network::{
    for_each_tensor, for_each_tensor_with_role, largest_tensor, macs_per_frame, parameter_count,
    quantize_container, tensor_count, write_container_as, BranchInput, ModelConfig, Network,
    NetworkArena, NetworkError, Proposal, Stages, TensorRole, NO_CELL,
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

/// A container of `weights`' values (int8 ones dequantized), every linear weight int8 or none.
fn rewritten(
    weights: &Weights<'_, ModelConfig>,
    int8: bool,
) -> (Box<network_support::Aligned>, usize) {
    let mut buf = Box::new(network_support::Aligned([0; network_support::CAPACITY]));
    let mut scratch = vec![0.0; largest_tensor()];
    let len = quantize_container(weights, |_| !int8, &mut scratch, &mut buf.0).unwrap();
    (buf, len)
}

fn proposal_bits(p: &[Proposal]) -> Vec<u32> {
    p.iter()
        .flat_map(|p| p.center.into_iter().chain([p.yaw, p.score]))
        .map(f32::to_bits)
        .collect()
}

#[test]
fn int8_weights_give_the_bits_of_their_dequantized_floats() {
    let (buf, len) = seeded_weights(9);
    let float = open(&buf.0[..len]).unwrap();
    let (int8_buf, int8_len) = rewritten(&float, true);
    let int8 = open(&int8_buf.0[..int8_len]).unwrap();
    // Every linear weight is int8, everything else f32.
    for_each_tensor_with_role(|name, shape, role| {
        let expected = match role {
            TensorRole::LinearWeight => Dtype::I8PerRow,
            TensorRole::Other => Dtype::F32,
        };
        assert_eq!(int8.dtype(name, shape), Ok(expected), "{name}");
    });
    assert!(int8_len * 10 < len * 3, "{int8_len} bytes against {len}");
    // The same model with the dequantized values stored as f32.
    let (deq_buf, deq_len) = rewritten(&int8, false);
    let dequantized = open(&deq_buf.0[..deq_len]).unwrap();

    let mut arena = Box::new(NetworkArena::new());
    let x = inputs(11);
    let [int8_net, deq_net, float_net] =
        [&int8, &dequantized, &float].map(|w| Network::load(w).unwrap());
    for with_image in [true, false] {
        let a = run(&int8_net, &mut arena, &x, with_image, Stages::ALL);
        let b = run(&deq_net, &mut arena, &x, with_image, Stages::ALL);
        let f = run(&float_net, &mut arena, &x, with_image, Stages::ALL);
        assert_finite(&a);
        assert_eq!(proposal_bits(&a), proposal_bits(&b));
        // Quantization really changed the weights (so the comparison above means something).
        assert_ne!(proposal_bits(&a), proposal_bits(&f));
    }
}

#[test]
fn int8_containers_are_checked_on_load() {
    let (buf, len) = seeded_weights(10);
    let float = open(&buf.0[..len]).unwrap();
    let (mut int8_buf, int8_len) = rewritten(&float, true);
    let bytes = &mut int8_buf.0[..int8_len];
    let header_len = u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize;
    let data = pvtrack_nn::weights::data_start(header_len);
    // A NaN scale in the first linear layer.
    let offset = open(bytes).unwrap().entries()[0].offset as usize;
    assert_eq!(open(bytes).unwrap().entries()[0].name, "point.mlp.0.weight");
    let scale = data + offset;
    let saved: [u8; 4] = bytes[scale..scale + 4].try_into().unwrap();
    bytes[scale..scale + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    reseal(bytes);
    match Network::load(&open(bytes).unwrap()) {
        Err(NetworkError::Weights(WeightsError::BadQuantization { name })) => {
            assert_eq!(name.as_str(), "point.mlp.0.weight")
        }
        other => panic!("expected a bad scale, got {:?}", other.err()),
    }
    bytes[scale..scale + 4].copy_from_slice(&saved);
    // An embedding marked int8 (its row's last byte is the dtype): the layer takes only f32.
    let at = find(bytes, b"fusion.empty.weight") + "fusion.empty.weight".len();
    let offset_len = 1 + (bytes[at + 3..].iter().position(|b| b & 0x80 == 0).unwrap());
    let dtype = at + 3 + offset_len;
    assert_eq!(bytes[dtype], 0);
    bytes[dtype] = 1;
    reseal(bytes);
    match Network::load(&open(bytes).unwrap()) {
        Err(NetworkError::Weights(WeightsError::WrongDtype { name, found })) => {
            assert_eq!(name.as_str(), "fusion.empty.weight");
            assert_eq!(found, Dtype::I8PerRow);
        }
        other => panic!("expected a wrong dtype, got {:?}", other.err()),
    };
}

#[test]
fn the_writer_refuses_to_quantize_a_non_finite_weight() {
    let mut buf = Box::new(network_support::Aligned([0; network_support::CAPACITY]));
    let mut value = pvtrack_tracker::network::random_init(1);
    let result = write_container_as(
        &mut buf.0,
        |_| true,
        |name, shape, i| {
            if name == "spvt.1.ca.key.weight" && i == 17 {
                f32::NAN
            } else {
                value(name, shape, i)
            }
        },
    );
    assert_eq!(result, Err(NetworkError::NotQuantizable));
}
