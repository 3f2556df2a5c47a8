//! `cargo xtask firmware`: build the Cortex-M7 firmware with a recorded
//! sequence (and the weights, when a model exists), run it under QEMU,
//! compare every box and link frame with the host's run of the same bytes,
//! and report memory and per-frame cost.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use pvtrack_tracker::{TrackOutput, TrackState};

use crate::host::{run_host, Row, TrackerKind};
use crate::{cargo, cross_target_dir, root, run, NO_STD_TARGET};
use pvtrack_tracker::recording::camera::CameraFrames;

/// The shipped model, relative to the workspace root.
pub const DEFAULT_MODEL: &str = "models/pvtrack.pvw";

/// Largest difference allowed between the firmware's and the host's boxes.
const POSITION_TOLERANCE: f32 = 1e-3;
const ANGLE_TOLERANCE: f32 = 1e-3;
/// QEMU `-icount shift=0` runs one instruction per virtual nanosecond and
/// mps2-an500's SysTick counts the 25 MHz system clock: 40 instructions a tick.
const INSTRUCTIONS_PER_TICK: u64 = 40;
/// The design's budgets.
const RAM_BUDGET: u64 = 512 * 1024;
const WEIGHTS_BUDGET: u64 = 1_200 * 1024;
/// mps2-an500's ZBT SSRAM1, where the image (code, constants, weights, recording) lives.
const FLASH_SIZE: u64 = 4 << 20;
/// Deterministic timing: the slowest frame within this factor of the median.
const MAX_OVER_MEDIAN: f64 = 1.10;
/// Frequency of the co-processor the estimate is for, Hz.
const TARGET_HZ: f64 = 480e6;
const QEMU_TIMEOUT: Duration = Duration::from_secs(600);

/// What `cargo xtask firmware` was asked for.
#[derive(Debug, Default)]
pub struct Options {
    /// `--model FILE`: must exist. Without it, [`DEFAULT_MODEL`] if present, else the baseline.
    pub model: Option<PathBuf>,
    /// `--baseline`: the classical tracker even when a model exists.
    pub baseline: bool,
    /// `--int8`: the model quantized as `pvtrack quantize` does it (its linear layers int8,
    /// the layers of `KEEP_F32` f32), written beside the firmware and embedded instead.
    pub int8: bool,
    /// `--recording REC --camera CAM`: replay these instead of the default scene.
    pub recording: Option<(PathBuf, PathBuf)>,
}

/// The tracker the options name; a missing `--model` file is an error naming it, a missing
/// default model falls back to the baseline, loudly.
fn tracker_kind(options: &Options) -> Result<TrackerKind, String> {
    if options.baseline {
        return Ok(TrackerKind::Baseline);
    }
    if let Some(path) = &options.model {
        if !path.is_file() {
            return Err(format!("model {} not found", path.display()));
        }
        return Ok(TrackerKind::PvTrack(path.clone()));
    }
    let default = root().join(DEFAULT_MODEL);
    if default.is_file() {
        return Ok(TrackerKind::PvTrack(default));
    }
    eprintln!("################################################################");
    eprintln!(
        "firmware: NO MODEL at {} — running the classical BASELINE",
        default.display()
    );
    eprintln!("firmware: tracker instead of PvTracker (pass --model FILE, or make");
    eprintln!("firmware: one for development with `cargo xtask random-model FILE`)");
    eprintln!("################################################################");
    Ok(TrackerKind::Baseline)
}

pub fn firmware(options: Options) -> Result<(), String> {
    let mut kind = tracker_kind(&options)?;
    let dir = root().join("target/firmware");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    if options.int8 {
        let TrackerKind::PvTrack(model) = &kind else {
            return Err("--int8 needs a model (--model FILE, or the shipped one)".into());
        };
        kind = TrackerKind::PvTrack(write_int8(model, &dir)?);
    }
    let (recording, camera) = match options.recording {
        Some(paths) => paths,
        None => {
            let w = crate::scene::write_default_recording(&dir, kind.selection())?;
            (w.recording, w.camera)
        }
    };
    let read = |p: &Path| std::fs::read(p).map_err(|e| format!("{}: {e}", p.display()));
    let bytes = read(&recording)?;
    let camera_bytes = read(&camera)?;
    let cam = CameraFrames::parse(&camera_bytes).map_err(|e| e.to_string())?;
    let host = run_host(&bytes, &cam, &kind)?;
    let elf = build(&recording, &camera, &kind)?;
    let output = run_qemu(&elf)?;
    let (rows, mem) = parse_output(&output)?;
    compare(&host, &rows)?;
    let sizes = Embedded {
        recording: bytes.len() as u64,
        // The baseline reads no image, so the firmware does not link the camera file.
        camera: match &kind {
            TrackerKind::PvTrack(_) => camera_bytes.len() as u64,
            TrackerKind::Baseline => 0,
        },
        weights: match &kind {
            TrackerKind::PvTrack(p) => std::fs::metadata(p).map_or(0, |m| m.len()),
            TrackerKind::Baseline => 0,
        },
    };
    report(&elf, &rows, mem, &sizes, &kind)?;
    eprintln!(
        "firmware ({}): {} frames agree with the host within {POSITION_TOLERANCE} m / {ANGLE_TOLERANCE} rad, link frames byte-identical",
        kind_name(&kind),
        rows.len()
    );
    Ok(())
}

/// `model` quantized into `dir` (the shipped defaults of `pvtrack quantize`); its path.
fn write_int8(model: &Path, dir: &Path) -> Result<PathBuf, String> {
    use pvtrack_tracker::network::{container_len, largest_tensor, quantize_container, KEEP_F32};
    let bytes = crate::host::AlignedModel::read(model)?;
    let weights = pvtrack_nn::Weights::open(bytes.bytes())
        .map_err(|e| format!("model {}: {e}", model.display()))?;
    let mut out = vec![0u8; container_len()];
    let mut scratch = vec![0.0; largest_tensor()];
    let keep = |name: &str| KEEP_F32.iter().any(|prefix| name.starts_with(prefix));
    let len = quantize_container(&weights, keep, &mut scratch, &mut out)
        .map_err(|e| format!("model {}: {e}", model.display()))?;
    let stem = model
        .file_stem()
        .map_or("model".into(), |s| s.to_string_lossy());
    let path = dir.join(format!("{stem}-int8.pvw"));
    std::fs::write(&path, &out[..len]).map_err(|e| format!("{}: {e}", path.display()))?;
    eprintln!(
        "firmware: {} quantized to int8 as {} ({len} bytes)",
        model.display(),
        path.display()
    );
    Ok(path)
}

fn kind_name(kind: &TrackerKind) -> String {
    match kind {
        TrackerKind::Baseline => "baseline tracker".into(),
        TrackerKind::PvTrack(p) => format!("PvTracker, weights {}", p.display()),
    }
}

/// Bytes the firmware embeds besides its code.
struct Embedded {
    recording: u64,
    camera: u64,
    weights: u64,
}

fn build(recording: &Path, camera: &Path, kind: &TrackerKind) -> Result<PathBuf, String> {
    let manifest = root().join("examples/firmware-cortex-m7");
    let mut c = cargo();
    c.current_dir(&manifest);
    c.args(["build", "--release", "--target-dir"])
        .arg(cross_target_dir());
    let absolute = |p: &Path| {
        p.canonicalize()
            .map_err(|e| format!("{}: {e}", p.display()))
    };
    c.env("PVTRACK_RECORDING", absolute(recording)?);
    c.env("PVTRACK_CAMERA", absolute(camera)?);
    match kind {
        TrackerKind::PvTrack(weights) => {
            c.args(["--features", "pvtrack"]);
            c.env("PVTRACK_WEIGHTS", absolute(weights)?);
        }
        TrackerKind::Baseline => {
            c.env_remove("PVTRACK_WEIGHTS");
        }
    }
    run(c)?;
    Ok(cross_target_dir()
        .join(NO_STD_TARGET)
        .join("release/firmware-cortex-m7"))
}

fn run_qemu(elf: &Path) -> Result<String, String> {
    let mut c = Command::new("qemu-system-arm");
    c.args([
        "-cpu",
        "cortex-m7",
        "-machine",
        "mps2-an500",
        "-nographic",
        "-monitor",
        "none",
    ]);
    c.args([
        "-semihosting-config",
        "enable=on,target=native",
        "-icount",
        "shift=0",
        "-kernel",
    ]);
    c.arg(elf);
    c.stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .stdin(Stdio::null());
    eprintln!("+ {c:?}");
    let mut child = c.spawn().map_err(|e| {
        format!(
            "cannot start qemu-system-arm ({e}); install it: apt-get install -y qemu-system-arm"
        )
    })?;
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().map_err(|e| e.to_string())? {
            let mut out = String::new();
            use std::io::Read;
            child
                .stdout
                .take()
                .unwrap()
                .read_to_string(&mut out)
                .map_err(|e| e.to_string())?;
            if !status.success() {
                return Err(format!("firmware exited with {status}; output:\n{out}"));
            }
            return Ok(out);
        }
        if start.elapsed() > QEMU_TIMEOUT {
            let _ = child.kill();
            return Err(format!("qemu did not finish within {QEMU_TIMEOUT:?}"));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn parse_state(s: &str) -> Result<TrackState, String> {
    match s {
        "tracking" => Ok(TrackState::Tracking),
        "compensating" => Ok(TrackState::Compensating),
        "lost" => Ok(TrackState::Lost),
        other => Err(format!("unknown state {other:?}")),
    }
}

/// Statics and peak stack as the firmware measured them: (data, bss, stack).
type Memory = (u64, u64, u64);

fn parse_stages(f: &[&str], line: &str) -> Result<Option<[u64; 3]>, String> {
    if f[12..15].iter().all(|s| *s == "-") {
        return Ok(None);
    }
    let n = |s: &str| {
        s.parse::<u64>()
            .map_err(|_| format!("bad stage ticks in {line:?}"))
    };
    Ok(Some([n(f[12])?, n(f[13])?, n(f[14])?]))
}

fn parse_output(out: &str) -> Result<(Vec<Row>, Memory), String> {
    let mut rows = Vec::new();
    let mut mem = None;
    let mut done = false;
    for line in out.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        let num = |i: usize| -> Result<f32, String> {
            f.get(i)
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| format!("bad firmware line {line:?}"))
        };
        match f.first().copied() {
            Some("frame") if f.len() == 15 => {
                let state = parse_state(f[2])?;
                let bbox = pvtrack_geometry::Box3::new(
                    [num(4)?, num(5)?, num(6)?],
                    num(7)?,
                    num(8)?,
                    num(9)?,
                    num(10)?,
                );
                let ticks = f[11]
                    .parse()
                    .map_err(|_| format!("bad ticks in {line:?}"))?;
                rows.push(Row {
                    state,
                    output: TrackOutput {
                        bbox,
                        confidence: num(3)?,
                        state,
                    },
                    ticks,
                    stages: parse_stages(&f, line)?,
                    link: String::new(),
                });
            }
            Some("link") if f.len() == 2 => match rows.last_mut() {
                Some(row) => row.link = f[1].to_string(),
                None => return Err(format!("link line before any frame: {line:?}")),
            },
            Some("mem") if f.len() == 7 => {
                let n = |i: usize| {
                    f[i].parse::<u64>()
                        .map_err(|_| format!("bad mem line {line:?}"))
                };
                mem = Some((n(2)?, n(4)?, n(6)?));
            }
            Some("done") => done = true,
            Some("error") => return Err(format!("firmware: {line}")),
            _ => {}
        }
    }
    if !done {
        return Err(format!("firmware output ended early:\n{out}"));
    }
    Ok((rows, mem.ok_or("firmware printed no memory line")?))
}

fn compare(host: &[Row], target: &[Row]) -> Result<(), String> {
    if host.len() != target.len() {
        return Err(format!(
            "host ran {} frames, firmware {}",
            host.len(),
            target.len()
        ));
    }
    for (i, (h, t)) in host.iter().zip(target).enumerate() {
        let (a, b) = (h.output.bbox, t.output.bbox);
        let dp = (0..3)
            .map(|k| (a.center[k] - b.center[k]).abs())
            .fold(0.0, f32::max);
        let ds = [(a.w, b.w), (a.l, b.l), (a.h, b.h)]
            .iter()
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max);
        let dyaw = pvtrack_geometry::wrap_angle(a.yaw - b.yaw).abs();
        if h.link != t.link {
            return Err(format!(
                "frame {i}: link frames differ: host {} vs firmware {}",
                h.link, t.link
            ));
        }
        if h.state != t.state
            || dp > POSITION_TOLERANCE
            || ds > POSITION_TOLERANCE
            || dyaw > ANGLE_TOLERANCE
        {
            return Err(format!(
                "frame {i}: host {:?} vs firmware {:?}",
                h.output, t.output
            ));
        }
    }
    Ok(())
}

/// Bytes of the ELF's allocated sections: (vector table + text, rodata, data, bss).
fn section_sizes(elf: &Path) -> Result<[u64; 4], String> {
    use object::{Object, ObjectSection};
    let data = std::fs::read(elf).map_err(|e| format!("{}: {e}", elf.display()))?;
    let file = object::File::parse(&*data).map_err(|e| e.to_string())?;
    let size = |name: &str| file.section_by_name(name).map_or(0, |s| s.size());
    Ok([
        size(".vector_table") + size(".text"),
        size(".rodata"),
        size(".data"),
        size(".bss"),
    ])
}

fn median(mut v: Vec<u64>) -> u64 {
    v.sort_unstable();
    v.get(v.len() / 2).copied().unwrap_or(0)
}

fn ms(instructions: f64) -> f64 {
    instructions / TARGET_HZ * 1e3
}

fn report(
    elf: &Path,
    rows: &[Row],
    mem: Memory,
    embedded: &Embedded,
    kind: &TrackerKind,
) -> Result<(), String> {
    let [text, rodata, data, bss] = section_sizes(elf)?;
    let flash = text + rodata + data;
    let (fw_data, fw_bss, stack) = mem;
    if (fw_data, fw_bss) != (data, bss) {
        eprintln!("note: firmware saw data {fw_data} / bss {fw_bss}, ELF says {data} / {bss}");
    }
    let ram = data + bss + stack;
    let inputs = embedded.recording + embedded.camera;
    println!("tracker: {}", kind_name(kind));
    println!("memory (ELF sections, peak stack painted and scanned after the run):");
    println!("  flash  {flash:>8} B  = text {text} + rodata {rodata} + data image {data}  (mps2-an500 code SRAM {FLASH_SIZE})");
    println!(
        "    of it: weights {} B, recorded input {inputs} B (scans {} + camera {}), program {} B",
        embedded.weights,
        embedded.recording,
        embedded.camera,
        flash.saturating_sub(inputs + embedded.weights)
    );
    println!("  RAM    {ram:>8} B  = data {data} + bss {bss} + peak stack {stack}  (budget {RAM_BUDGET})");
    match kind {
        TrackerKind::PvTrack(_) => {
            println!("  weights {} B (budget {WEIGHTS_BUDGET})", embedded.weights)
        }
        TrackerKind::Baseline => {
            println!("  weights 0 B (the classical baseline: no model was given)")
        }
    }
    println!();
    let k = INSTRUCTIONS_PER_TICK;
    println!("per-frame cost (QEMU -icount shift=0, SysTick ticks × {k} = instructions):");
    println!("  frame  state          ticks      instructions   prepare     network    conclude");
    for (i, r) in rows.iter().enumerate() {
        let stages = match r.stages {
            Some([p, n, c]) => format!("{:>10}  {:>10}  {:>10}", p * k, n * k, c * k),
            None => String::new(),
        };
        println!(
            "  {i:>5}  {:<13}  {:>9}  {:>12}  {stages}",
            format!("{:?}", r.state),
            r.ticks,
            r.ticks * k
        );
    }
    // Frame 0 is init, which is not an update.
    let updates: Vec<u64> = rows.iter().skip(1).map(|r| r.ticks).collect();
    let max = updates.iter().copied().max().unwrap_or(0) as f64;
    let med = median(updates) as f64;
    let ratio = max / med;
    let instr = med * k as f64;
    println!("  update: median {:.0} instructions, max {:.0}, max/median {ratio:.3} (goal ≤ {MAX_OVER_MEDIAN})", instr, max * k as f64);
    println!("  at {:.0} MHz, assuming 1.0 cycle per instruction (Cortex-M7 dual-issue is 0.6–1.2 on such code; FPU-heavy loops with flash wait states nearer 1.2): median {:.2} ms per update", TARGET_HZ / 1e6, ms(instr));
    let staged: Vec<[u64; 3]> = rows.iter().skip(1).filter_map(|r| r.stages).collect();
    if !staged.is_empty() {
        let stage = |j: usize| median(staged.iter().map(|s| s[j]).collect()) as f64 * k as f64;
        let (p, n, c) = (stage(0), stage(1), stage(2));
        println!(
            "  stages (median instructions): prepare {p:.0} / network {n:.0} / conclude {c:.0} = {:.2} / {:.2} / {:.2} ms at 480 MHz, CPI 1",
            ms(p),
            ms(n),
            ms(c)
        );
    }
    if ram > RAM_BUDGET {
        return Err(format!("RAM {ram} B is over the {RAM_BUDGET} B budget"));
    }
    if embedded.weights > WEIGHTS_BUDGET {
        return Err(format!(
            "weights {} B are over the {WEIGHTS_BUDGET} B budget",
            embedded.weights
        ));
    }
    if ratio > MAX_OVER_MEDIAN {
        return Err(format!(
            "per-frame cost is not deterministic enough: max/median {ratio:.3} > {MAX_OVER_MEDIAN}"
        ));
    }
    Ok(())
}
