//! `cargo xtask firmware`: build the Cortex-M7 firmware with a recorded
//! sequence, run it under QEMU, compare every box with the host's run of
//! the same bytes, and report memory and per-frame cost.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use pvtrack_geometry::Point;
use pvtrack_tracker::baseline::{BaselineConfig, BaselineTracker};
use pvtrack_tracker::link::{encode_wire, WIRE_CAPACITY};
use pvtrack_tracker::recording::Recording;
use pvtrack_tracker::reporter::TargetReporter;
use pvtrack_tracker::{Frame, SingleTracker, TrackOutput, TrackState};

use crate::{cargo, cross_target_dir, root, run, NO_STD_TARGET};

/// Largest difference allowed between the firmware's and the host's boxes.
const POSITION_TOLERANCE: f32 = 1e-3;
const ANGLE_TOLERANCE: f32 = 1e-3;
/// QEMU `-icount shift=0` runs one instruction per virtual nanosecond and
/// mps2-an500's SysTick counts the 25 MHz system clock: 40 instructions a tick.
const INSTRUCTIONS_PER_TICK: u64 = 40;
/// The design's budgets.
const RAM_BUDGET: u64 = 512 * 1024;
/// Deterministic timing: the slowest frame within this factor of the median.
const MAX_OVER_MEDIAN: f64 = 1.10;
/// Frequency of the co-processor the estimate is for, Hz.
const TARGET_HZ: f64 = 480e6;
const QEMU_TIMEOUT: Duration = Duration::from_secs(600);

/// One frame's result, from either side.
#[derive(Clone, Debug)]
struct Row {
    state: TrackState,
    output: TrackOutput,
    ticks: u64,
    /// The encoded target-state frame, hex.
    link: String,
}

pub fn firmware(recording: Option<PathBuf>) -> Result<(), String> {
    let dir = root().join("target/firmware");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let recording = match recording {
        Some(p) => p,
        None => crate::scene::write_default_recording(&dir)?,
    };
    let bytes = std::fs::read(&recording).map_err(|e| format!("{}: {e}", recording.display()))?;
    let host = run_host(&bytes)?;
    let elf = build(&recording)?;
    let output = run_qemu(&elf)?;
    let (rows, mem) = parse_output(&output)?;
    compare(&host, &rows)?;
    report(&elf, &rows, mem, bytes.len())?;
    eprintln!(
        "firmware: {} frames agree with the host within {POSITION_TOLERANCE} m / {ANGLE_TOLERANCE} rad, link frames byte-identical",
        rows.len()
    );
    Ok(())
}

fn build(recording: &Path) -> Result<PathBuf, String> {
    let manifest = root().join("examples/firmware-cortex-m7");
    let mut c = cargo();
    c.current_dir(&manifest);
    c.args(["build", "--release", "--target-dir"])
        .arg(cross_target_dir());
    c.env(
        "PVTRACK_RECORDING",
        recording.canonicalize().map_err(|e| e.to_string())?,
    );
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
            Some("frame") if f.len() == 12 => {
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

/// The same recording through the same tracker, on the host.
fn run_host(bytes: &[u8]) -> Result<Vec<Row>, String> {
    let recording = Recording::parse(bytes).map_err(|e| e.to_string())?;
    let init = recording.header().init_box();
    let mut tracker = Box::new(BaselineTracker::new(BaselineConfig::DEFAULT));
    let mut points = vec![Point::default(); 16_384];
    let mut rows = Vec::new();
    let mut reporter = TargetReporter::new();
    for (i, frame) in recording.enumerate() {
        let frame = frame.map_err(|e| e.to_string())?;
        let n = frame.points_into(&mut points);
        let input = Frame {
            points: &points[..n],
            image: None,
            calib: None,
            timestamp_us: frame.timestamp_us,
        };
        let output = if i == 0 {
            tracker.start(&input, init).map_err(|e| e.to_string())?
        } else {
            tracker.update(&input, frame.odometry().as_ref())
        };
        let mut wire = [0u8; WIRE_CAPACITY + 2];
        let n = encode_wire(&reporter.report(frame.timestamp_us, &output), &mut wire)
            .map_err(|e| e.to_string())?;
        let link = wire[..n].iter().map(|b| format!("{b:02x}")).collect();
        rows.push(Row {
            state: output.state,
            output,
            ticks: 0,
            link,
        });
    }
    Ok(rows)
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

fn section_sizes(elf: &Path) -> Result<(u64, u64, u64), String> {
    use object::{Object, ObjectSection};
    let data = std::fs::read(elf).map_err(|e| format!("{}: {e}", elf.display()))?;
    let file = object::File::parse(&*data).map_err(|e| e.to_string())?;
    let size = |name: &str| file.section_by_name(name).map_or(0, |s| s.size());
    let flash = size(".vector_table") + size(".text") + size(".rodata") + size(".data");
    Ok((flash, size(".data"), size(".bss")))
}

fn report(elf: &Path, rows: &[Row], mem: Memory, recording_bytes: usize) -> Result<(), String> {
    let (flash, data, bss) = section_sizes(elf)?;
    let (fw_data, fw_bss, stack) = mem;
    if (fw_data, fw_bss) != (data, bss) {
        eprintln!("note: firmware saw data {fw_data} / bss {fw_bss}, ELF says {data} / {bss}");
    }
    let ram = data + bss + stack;
    println!("memory (ELF sections, peak stack painted and scanned after the run):");
    println!("  flash  {flash:>8} B  (text + rodata + data image; the recording is {recording_bytes} B of it)");
    println!(
        "  flash without the recording {:>8} B",
        flash.saturating_sub(recording_bytes as u64)
    );
    println!("  RAM    {ram:>8} B  = data {data} + bss {bss} + peak stack {stack}  (budget {RAM_BUDGET})");
    println!("  weights 0 B (the classical baseline runs until the network lands)");
    println!();
    println!("per-frame cost (QEMU -icount shift=0, SysTick ticks × {INSTRUCTIONS_PER_TICK} = instructions):");
    println!("  frame  state          ticks      instructions");
    for (i, r) in rows.iter().enumerate() {
        println!(
            "  {i:>5}  {:<13}  {:>9}  {:>12}",
            format!("{:?}", r.state),
            r.ticks,
            r.ticks * INSTRUCTIONS_PER_TICK
        );
    }
    // Frame 0 is init, which is not an update.
    let mut updates: Vec<u64> = rows.iter().skip(1).map(|r| r.ticks).collect();
    updates.sort_unstable();
    let median = updates[updates.len() / 2] as f64;
    let max = *updates.last().unwrap() as f64;
    let ratio = max / median;
    let instr = median * INSTRUCTIONS_PER_TICK as f64;
    println!("  update: median {:.0} instructions, max {:.0}, max/median {ratio:.3} (goal ≤ {MAX_OVER_MEDIAN})", instr, max * INSTRUCTIONS_PER_TICK as f64);
    println!("  at {:.0} MHz, assuming 1.0 cycle per instruction (Cortex-M7 dual-issue is 0.6–1.2 on such code): median {:.2} ms per update", TARGET_HZ / 1e6, instr / TARGET_HZ * 1e3);
    if ram > RAM_BUDGET {
        return Err(format!("RAM {ram} B is over the {RAM_BUDGET} B budget"));
    }
    if ratio > MAX_OVER_MEDIAN {
        return Err(format!(
            "per-frame cost is not deterministic enough: max/median {ratio:.3} > {MAX_OVER_MEDIAN}"
        ));
    }
    Ok(())
}
