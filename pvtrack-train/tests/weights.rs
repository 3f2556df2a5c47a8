//! The weights container: a round trip, and every error variant from bytes built to provoke it.

use pvtrack_nn::config::MAX_TENSORS;
use pvtrack_nn::quant::dequantize;
use pvtrack_nn::weights::{Dtype, Header, TensorEntry, PRELUDE_LEN};
use pvtrack_nn::{Shape, Weights, WeightsError};
use pvtrack_train::weights_file::{self, assemble, reseal, AlignedBytes, WeightsWriter};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Config {
    channels: u32,
    heads: u32,
    temperature: f32,
}

const CONFIG: Config = Config {
    channels: 4,
    heads: 2,
    temperature: 0.1,
};

fn sample() -> AlignedBytes {
    let mut writer = WeightsWriter::new(CONFIG);
    let w: Vec<f32> = (0..12).map(|i| i as f32 * 0.5 - 2.0).collect();
    writer
        .add("layer.weight", &[3, 4], &w)
        .unwrap()
        .add("layer.bias", &[3], &[1.0, -1.0, 0.25])
        .unwrap();
    AlignedBytes::new(&writer.to_bytes().unwrap())
}

fn expected() -> [(&'static str, Shape); 2] {
    [
        ("layer.weight", Shape::of([3, 4])),
        ("layer.bias", Shape::of([3])),
    ]
}

fn open(bytes: &[u8]) -> Result<Weights<'_, Config>, WeightsError> {
    Weights::open(bytes)
}

/// A container whose table is exactly `entries` (all f32) over `data_len` zero bytes.
fn with_table(entries: &[(&str, &[u32], u32)], data_len: usize) -> AlignedBytes {
    let typed: Vec<_> = entries
        .iter()
        .map(|&(name, shape, offset)| (name, shape, offset, Dtype::F32))
        .collect();
    with_typed_table(&typed, &vec![0; data_len])
}

/// A container whose table is exactly `entries` over `data`.
fn with_typed_table(entries: &[(&str, &[u32], u32, Dtype)], data: &[u8]) -> AlignedBytes {
    let mut tensors = heapless::Vec::<TensorEntry<'_>, MAX_TENSORS>::new();
    for &(name, shape, offset, dtype) in entries {
        tensors
            .push(TensorEntry {
                name,
                shape: heapless::Vec::from_slice(shape).unwrap(),
                offset,
                dtype,
            })
            .unwrap();
    }
    let header = postcard::to_stdvec(&Header {
        config: CONFIG,
        tensors,
    })
    .unwrap();
    AlignedBytes::new(&assemble(&header, data).unwrap())
}

#[test]
fn round_trip_reads_in_place() {
    let bytes = sample();
    let weights = open(bytes.as_bytes()).unwrap();
    assert_eq!(*weights.config(), CONFIG);
    weights.check(&expected()).unwrap();
    let w = weights.tensor("layer.weight", Shape::of([3, 4])).unwrap();
    assert_eq!(w.data()[0], -2.0);
    assert_eq!(w.data()[11], 3.5);
    let b = weights.tensor("layer.bias", Shape::of([3])).unwrap();
    assert_eq!(b.data(), &[1.0, -1.0, 0.25]);
    // In place: the floats live inside the byte slice.
    let range = bytes.as_bytes().as_ptr_range();
    assert!(range.contains(&b.data().as_ptr().cast()));
}

#[test]
fn file_round_trip_and_errors_name_the_file() {
    let dir = std::env::temp_dir().join(format!("pvtrack-weights-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("model.pvtw");
    let mut writer = WeightsWriter::new(CONFIG);
    writer.add("x", &[2], &[1.0, 2.0]).unwrap();
    writer.write_file(&path).unwrap();
    let bytes = AlignedBytes::read(&path).unwrap();
    let weights: Weights<'_, Config> = weights_file::open(&path, &bytes).unwrap();
    assert_eq!(
        weights.tensor("x", Shape::of([2])).unwrap().data(),
        &[1.0, 2.0]
    );

    let mut raw = std::fs::read(&path).unwrap();
    raw[0] = b'X';
    std::fs::write(&path, &raw).unwrap();
    let bytes = AlignedBytes::read(&path).unwrap();
    let err = weights_file::open::<Config>(&path, &bytes).unwrap_err();
    assert!(err.to_string().contains("model.pvtw"), "{err}");
    let missing = dir.join("absent.pvtw");
    let err = AlignedBytes::read(&missing).unwrap_err();
    assert!(err.to_string().contains("absent.pvtw"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn truncated() {
    let bytes = sample();
    let all = bytes.as_bytes();
    assert!(matches!(
        open(&all[..8]),
        Err(WeightsError::Truncated { .. })
    ));
    assert!(matches!(open(&[]), Err(WeightsError::Truncated { .. })));
    // The header length points past the end.
    let mut raw = all.to_vec();
    raw[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(open(&raw), Err(WeightsError::Truncated { .. })));
    // Cut inside the data: the CRC no longer matches, or the length is too short.
    let cut = &all[..PRELUDE_LEN + 2];
    assert!(matches!(open(cut), Err(WeightsError::Truncated { .. })));
}

#[test]
fn bad_magic_and_version() {
    let mut raw = sample().as_bytes().to_vec();
    raw[1] = b'X';
    assert_eq!(
        open(&raw).unwrap_err(),
        WeightsError::BadMagic { found: *b"PXTW" }
    );
    let mut raw = sample().as_bytes().to_vec();
    raw[4..8].copy_from_slice(&7u32.to_le_bytes());
    reseal(&mut raw);
    assert_eq!(
        open(&raw).unwrap_err(),
        WeightsError::UnsupportedVersion { found: 7 }
    );
}

#[test]
fn bad_crc() {
    let mut raw = sample().as_bytes().to_vec();
    let n = raw.len();
    raw[n - 8] ^= 0x40;
    assert!(matches!(open(&raw), Err(WeightsError::BadCrc { .. })));
}

#[test]
fn bad_header() {
    let garbage = assemble(&[0xFF; 9], &[]).unwrap();
    assert_eq!(open(&garbage).unwrap_err(), WeightsError::BadHeader);
    // A valid header followed by a stray byte inside the declared length.
    let mut header = postcard::to_stdvec(&Header::<Config> {
        config: CONFIG,
        tensors: heapless::Vec::new(),
    })
    .unwrap();
    header.push(0);
    let raw = assemble(&header, &[]).unwrap();
    assert_eq!(open(&raw).unwrap_err(), WeightsError::BadHeader);
    // A table that claims one row more than a table can hold, and one whose rows run out.
    let mut config = postcard::to_stdvec(&CONFIG).unwrap();
    config.extend(postcard::to_stdvec(&(MAX_TENSORS + 1)).unwrap());
    let raw = assemble(&config, &[]).unwrap();
    assert_eq!(open(&raw).unwrap_err(), WeightsError::BadHeader);
    let mut short = postcard::to_stdvec(&CONFIG).unwrap();
    short.extend(postcard::to_stdvec(&2usize).unwrap());
    let raw = assemble(&short, &[]).unwrap();
    assert_eq!(open(&raw).unwrap_err(), WeightsError::BadHeader);
}

#[test]
fn open_into_builds_in_the_slot_and_empties_it_on_error() {
    // Two bad containers: one refused before the slot is written (its CRC), one refused
    // while its rows are read into the slot (two rows claimed, none there).
    let bytes = sample();
    let mut corrupt = bytes.as_bytes().to_vec();
    corrupt[PRELUDE_LEN + 1] ^= 0x40;
    let corrupt = AlignedBytes::new(&corrupt);
    let mut short = postcard::to_stdvec(&CONFIG).unwrap();
    short.extend(postcard::to_stdvec(&2usize).unwrap());
    let short = AlignedBytes::new(&assemble(&short, &[]).unwrap());

    let mut slot = None;
    let weights = Weights::open_into(bytes.as_bytes(), &mut slot).unwrap();
    weights.check(&expected()).unwrap();
    assert_eq!(weights.entries().len(), 2);
    // A bad container leaves nothing behind, whatever the slot held.
    assert!(Weights::<Config>::open_into(corrupt.as_bytes(), &mut slot).is_err());
    assert!(slot.is_none());
    Weights::open_into(bytes.as_bytes(), &mut slot).unwrap();
    let err = Weights::<Config>::open_into(short.as_bytes(), &mut slot).unwrap_err();
    assert_eq!(err, WeightsError::BadHeader);
    assert!(slot.is_none());
}

#[test]
fn table_errors() {
    let dup = with_table(&[("a", &[2], 0), ("a", &[2], 8)], 16);
    assert_eq!(
        open(dup.as_bytes()).unwrap_err(),
        WeightsError::DuplicateTensor { index: 1 }
    );
    let misaligned = with_table(&[("a", &[2], 2)], 16);
    assert_eq!(
        open(misaligned.as_bytes()).unwrap_err(),
        WeightsError::MisalignedTensor {
            index: 0,
            offset: 2
        }
    );
    let out_of_bounds = with_table(&[("a", &[2], 0), ("b", &[3], 8)], 16);
    assert_eq!(
        open(out_of_bounds.as_bytes()).unwrap_err(),
        WeightsError::TensorOutOfBounds { index: 1 }
    );
    let huge = with_table(&[("a", &[u32::MAX, u32::MAX, u32::MAX], 0)], 16);
    assert_eq!(
        open(huge.as_bytes()).unwrap_err(),
        WeightsError::TensorOutOfBounds { index: 0 }
    );
    let overlap = with_table(&[("a", &[2], 0), ("b", &[2], 4)], 16);
    assert_eq!(
        open(overlap.as_bytes()).unwrap_err(),
        WeightsError::OverlappingTensors {
            first: 0,
            second: 1
        }
    );
    // Empty tensors may share an offset.
    let empty = with_table(&[("a", &[0], 0), ("b", &[2], 0)], 8);
    assert!(open(empty.as_bytes()).is_ok());
}

#[test]
fn model_expectation_errors() {
    let bytes = sample();
    let weights = open(bytes.as_bytes()).unwrap();
    let err = weights.tensor("nope", Shape::of([3])).unwrap_err();
    assert!(matches!(err, WeightsError::MissingTensor { ref name } if name == "nope"));
    let err = weights.tensor("layer.bias", Shape::of([4])).unwrap_err();
    assert_eq!(
        err,
        WeightsError::ShapeMismatch {
            name: "layer.bias".try_into().unwrap(),
            found: Shape::of([3]),
        }
    );
    let only_weight = [("layer.weight", Shape::of([3, 4]))];
    assert_eq!(
        weights.check(&only_weight).unwrap_err(),
        WeightsError::UnexpectedTensor { index: 1 }
    );
    let more = [
        ("layer.weight", Shape::of([3, 4])),
        ("layer.bias", Shape::of([3])),
        ("other", Shape::of([1])),
    ];
    assert!(matches!(
        weights.check(&more),
        Err(WeightsError::MissingTensor { .. })
    ));
    // A long name is kept, truncated, in the error.
    let long = "x".repeat(200);
    let err = weights.tensor(&long, Shape::of([1])).unwrap_err();
    assert!(err.to_string().contains("xxxx"));
}

#[test]
fn misaligned_buffer_copies_instead() {
    let bytes = sample();
    let mut shifted = vec![0u8];
    shifted.extend_from_slice(bytes.as_bytes());
    let holder = AlignedBytes::new(&shifted);
    let unaligned = &holder.as_bytes()[1..];
    let weights = open(unaligned).unwrap();
    assert_eq!(
        weights.tensor("layer.bias", Shape::of([3])).unwrap_err(),
        WeightsError::MisalignedBuffer
    );
    let mut buf = [0.0f32; 16];
    let copied = weights
        .copy_tensor("layer.bias", Shape::of([3]), &mut buf)
        .unwrap();
    assert_eq!(copied.data(), &[1.0, -1.0, 0.25]);
    let mut small = [0.0f32; 2];
    assert_eq!(
        weights
            .copy_tensor("layer.bias", Shape::of([3]), &mut small)
            .unwrap_err(),
        WeightsError::BufferTooSmall {
            needed: 3,
            found: 2
        }
    );
}

#[test]
fn writer_refuses_bad_tensors() {
    let mut writer = WeightsWriter::new(CONFIG);
    assert!(writer.add("a", &[2, 2], &[1.0; 3]).is_err());
    assert!(writer.add("a", &[1, 1, 1, 1, 1], &[1.0]).is_err());
    writer.add("a", &[1], &[1.0]).unwrap();
    assert!(writer.add("a", &[1], &[1.0]).is_err());
}

/// The weights of `sample()` with the matrix quantized.
fn quantized_sample() -> (Vec<f32>, AlignedBytes) {
    let mut writer = WeightsWriter::new(CONFIG);
    let w: Vec<f32> = (0..12).map(|i| (i as f32 * 0.37).sin()).collect();
    writer
        .add("layer.bias", &[3], &[1.0, -1.0, 0.25])
        .unwrap()
        .add_quantized("layer.weight", &[3, 4], &w)
        .unwrap()
        .add("after", &[1], &[7.0])
        .unwrap();
    (w, AlignedBytes::new(&writer.to_bytes().unwrap()))
}

#[test]
fn int8_round_trip_reads_codes_and_scales_in_place() {
    let (w, bytes) = quantized_sample();
    let weights = open(bytes.as_bytes()).unwrap();
    let shape = Shape::of([3, 4]);
    assert_eq!(weights.dtype("layer.weight", shape), Ok(Dtype::I8PerRow));
    assert_eq!(weights.dtype("layer.bias", Shape::of([3])), Ok(Dtype::F32));
    let m = weights.quantized("layer.weight", shape).unwrap();
    assert_eq!(m.values().len(), 12);
    assert_eq!(m.scales().len(), 3);
    let range = bytes.as_bytes().as_ptr_range();
    assert!(range.contains(&m.values().as_ptr().cast()));
    let mut buf = [0.0f32; 12];
    let copied = weights
        .copy_tensor("layer.weight", shape, &mut buf)
        .unwrap();
    for (r, row) in copied.data().chunks(4).enumerate() {
        let scale = m.scales()[r];
        let max = w[r * 4..][..4].iter().fold(0.0f32, |a, v| a.max(v.abs()));
        assert_eq!(scale, max / 127.0);
        for (c, v) in row.iter().enumerate() {
            assert_eq!(*v, dequantize(m.values()[r * 4 + c], scale));
            assert!(
                (v - w[r * 4 + c]).abs() <= scale * 0.5001,
                "{v} {}",
                w[r * 4 + c]
            );
        }
    }
    // The tensor after the int8 one (12 codes: already a multiple of 4) and before it are intact.
    assert_eq!(
        weights.tensor("after", Shape::of([1])).unwrap().data(),
        &[7.0]
    );
    assert_eq!(
        weights.tensor("layer.bias", Shape::of([3])).unwrap().data(),
        &[1.0, -1.0, 0.25]
    );
}

#[test]
fn int8_and_f32_are_not_mixed_up() {
    let (_, bytes) = quantized_sample();
    let weights = open(bytes.as_bytes()).unwrap();
    assert_eq!(
        weights
            .tensor("layer.weight", Shape::of([3, 4]))
            .unwrap_err(),
        WeightsError::WrongDtype {
            name: "layer.weight".try_into().unwrap(),
            found: Dtype::I8PerRow,
        }
    );
    assert_eq!(
        weights.quantized("layer.bias", Shape::of([3])).unwrap_err(),
        WeightsError::WrongDtype {
            name: "layer.bias".try_into().unwrap(),
            found: Dtype::F32,
        }
    );
}

#[test]
fn int8_tables_are_checked() {
    // [2, 3] int8 needs 2 scales (8 bytes) and 6 codes: 14 bytes.
    let entry = [("q", &[2u32, 3][..], 0, Dtype::I8PerRow)];
    let short = with_typed_table(&entry, &[0; 12]);
    assert_eq!(
        open(short.as_bytes()).unwrap_err(),
        WeightsError::TensorOutOfBounds { index: 0 }
    );
    let overlapping = [
        ("q", &[2u32, 3][..], 0, Dtype::I8PerRow),
        ("f", &[1u32][..], 12, Dtype::F32),
    ];
    let raw = with_typed_table(&overlapping, &[0; 16]);
    assert_eq!(
        open(raw.as_bytes()).unwrap_err(),
        WeightsError::OverlappingTensors {
            first: 0,
            second: 1
        }
    );
    // A NaN or negative scale, and an int8 tensor that is not a matrix.
    let name = || "q".try_into().unwrap();
    for bad_scale in [f32::NAN, -1.0, f32::INFINITY] {
        let mut data = vec![0u8; 16];
        data[4..8].copy_from_slice(&bad_scale.to_le_bytes());
        let raw = with_typed_table(&entry, &data);
        let weights = open(raw.as_bytes()).unwrap();
        assert_eq!(
            weights.quantized("q", Shape::of([2, 3])).unwrap_err(),
            WeightsError::BadQuantization { name: name() }
        );
    }
    let vector = with_typed_table(&[("q", &[2u32][..], 0, Dtype::I8PerRow)], &[0; 12]);
    let weights = open(vector.as_bytes()).unwrap();
    assert_eq!(
        weights.quantized("q", Shape::of([2])).unwrap_err(),
        WeightsError::BadQuantization { name: name() }
    );
    // An unknown dtype is a header that does not decode.
    let good = with_typed_table(&entry, &[0; 16]);
    let mut raw = good.as_bytes().to_vec();
    let header_len = u32::from_le_bytes(raw[8..12].try_into().unwrap()) as usize;
    let last = PRELUDE_LEN + header_len - 1;
    assert_eq!(raw[last], 1, "the dtype is the header's last byte");
    raw[last] = 9;
    reseal(&mut raw);
    assert_eq!(open(&raw).unwrap_err(), WeightsError::BadHeader);
}

/// A table row as format version 1 wrote it: no dtype.
#[derive(Serialize)]
struct RowV1<'a> {
    name: &'a str,
    shape: heapless::Vec<u32, 4>,
    offset: u32,
}

#[test]
fn version_1_files_are_still_read_as_f32() {
    let rows: heapless::Vec<RowV1<'_>, 4> = heapless::Vec::from_iter([
        RowV1 {
            name: "w",
            shape: heapless::Vec::from_slice(&[2]).unwrap(),
            offset: 0,
        },
        RowV1 {
            name: "b",
            shape: heapless::Vec::from_slice(&[1]).unwrap(),
            offset: 8,
        },
    ]);
    let mut header = postcard::to_stdvec(&CONFIG).unwrap();
    header.extend(postcard::to_stdvec(&rows).unwrap());
    let data: Vec<u8> = [1.5f32, -2.0, 0.5]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let mut raw = assemble(&header, &data).unwrap();
    // As a version 2 file, the rows lack their dtype: refused.
    assert_eq!(
        open(AlignedBytes::new(&raw).as_bytes()).unwrap_err(),
        WeightsError::BadHeader
    );
    raw[4..8].copy_from_slice(&1u32.to_le_bytes());
    reseal(&mut raw);
    let bytes = AlignedBytes::new(&raw);
    let weights = open(bytes.as_bytes()).unwrap();
    assert_eq!(weights.dtype("w", Shape::of([2])), Ok(Dtype::F32));
    assert_eq!(
        weights.tensor("w", Shape::of([2])).unwrap().data(),
        &[1.5, -2.0]
    );
    assert_eq!(weights.tensor("b", Shape::of([1])).unwrap().data(), &[0.5]);
}

#[test]
fn writer_refuses_what_it_cannot_quantize() {
    let mut writer = WeightsWriter::new(CONFIG);
    assert!(writer.add_quantized("v", &[4], &[1.0; 4]).is_err());
    assert!(writer
        .add_quantized("m", &[2, 2], &[1.0, f32::NAN, 0.0, 1.0])
        .is_err());
    assert!(writer.add_quantized("m", &[2, 2], &[1.0; 3]).is_err());
    writer.add_quantized("m", &[2, 2], &[0.0; 4]).unwrap();
    assert!(writer.add_quantized("m", &[2, 2], &[0.0; 4]).is_err());
}
