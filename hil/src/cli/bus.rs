//! `hil bus ...`: tools for users at the bus.
//!
//! * `hil bus monitor <iface>`: decode and print live traffic (SI values, refusals and why).
//! * `hil bus load --joints 7 --rate 1000 [--json]`: the bus-load calculator; `--table` prints
//!   the table of `docs/protocol.md`, `--frame N` the bit breakdown of one N-byte frame.
//! * `hil bus param <iface> <node> [NAME [VALUE]]`: read every parameter of a joint, read one,
//!   or write one (the parameter service; writes only while the joint's motor is off).
//! * `hil bus dbc --joints 7`: the DBC file (`docs/can/arm7.dbc`).
//! * `hil bus doc [--write docs/protocol.md | --check docs/protocol.md]`: the generated sections.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand, ValueEnum};
use shared_model::wire::Validator;
use shared_model::wire::busload::{BitRates, CycleSpec, Stuffing, cycle_duration_ps, cycle_frames, frame_bits};

use crate::bus::socketcan::SocketCanTransport;
use crate::bus::{dbc, monitor, param, report};

/// `hil bus`.
#[derive(Debug, Args)]
pub struct BusArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: BusCommand,
}

/// The `hil bus` subcommands.
#[derive(Debug, Subcommand)]
pub enum BusCommand {
    /// Decode and print live traffic on a SocketCAN interface.
    Monitor(MonitorArgs),
    /// CAN FD bus load of one protocol cycle (worst-case bit stuffing).
    Load(LoadArgs),
    /// Read or write a joint's parameters over a SocketCAN interface (the parameter service).
    Param(ParamArgs),
    /// Print the DBC file describing the frames.
    Dbc {
        /// Joints on the bus (sets the command/gains frame lengths).
        #[arg(long, default_value_t = 7)]
        joints: u8,
        /// Write to this file instead of standard output.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Print the generated sections of docs/protocol.md, or update / check the file.
    Doc {
        /// Replace the generated sections in this file.
        #[arg(long, conflicts_with = "check")]
        write: Option<PathBuf>,
        /// Fail if the generated sections in this file are out of date.
        #[arg(long)]
        check: Option<PathBuf>,
    },
}

/// `hil bus monitor`.
#[derive(Debug, Args)]
pub struct MonitorArgs {
    /// Interface (vcan0, can0).
    pub iface: String,
    /// Stop after this many frames.
    #[arg(long)]
    pub count: Option<u64>,
    /// Stop after this many seconds.
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Also print the raw data bytes.
    #[arg(long)]
    pub raw: bool,
    /// Print frames/s and the bus load these frames would cause (actual stuffing) every second.
    #[arg(long)]
    pub stats: bool,
    /// Arbitration bit rate for --stats, bit/s.
    #[arg(long, default_value_t = 1_000_000)]
    pub nominal: u32,
    /// Data bit rate for --stats, bit/s.
    #[arg(long, default_value_t = 5_000_000)]
    pub data: u32,
}

/// `hil bus param`.
#[derive(Debug, Args)]
pub struct ParamArgs {
    /// Interface (vcan0, can0).
    pub iface: String,
    /// The joint's node id (1..=15).
    pub node: u8,
    /// Parameter name (e.g. WATCHDOG_TIME) or number (0x0400); none: read every defined one.
    pub param: Option<String>,
    /// Value to write (SI units, as listed by a read; negative values as they are: -0.5); none:
    /// read.
    #[arg(allow_negative_numbers = true)]
    pub value: Option<f32>,
    /// How long to wait for each response, ms.
    #[arg(long, default_value_t = 500)]
    pub timeout_ms: u64,
    /// Then store the joint's configuration in its non-volatile memory (motor off; a flash
    /// page erase takes up to 40 ms: the wait for this response is at least 1 s).
    #[arg(long)]
    pub save: bool,
}

/// Stuffing model of the calculator.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum StuffingArg {
    /// Worst case: the most stuff bits any data can cause.
    Worst,
    /// No stuff bits (lower bound).
    None,
}

/// `hil bus load`.
#[derive(Debug, Args)]
pub struct LoadArgs {
    /// Joints on the bus (1..=15).
    #[arg(long, default_value_t = 7)]
    pub joints: u8,
    /// Cycle rate, Hz.
    #[arg(long, default_value_t = 1000)]
    pub rate: u32,
    /// Arbitration (nominal) bit rate, bit/s.
    #[arg(long, default_value_t = 1_000_000)]
    pub nominal: u32,
    /// Data-phase bit rate, bit/s.
    #[arg(long, default_value_t = 5_000_000)]
    pub data: u32,
    /// The cycle carries the gains frames instead of the command frames (a joint in Impedance
    /// gets new gains).
    #[arg(long)]
    pub gains: bool,
    /// Include one heartbeat in the cycle.
    #[arg(long)]
    pub heartbeat: bool,
    /// Include one parameter request + response in the cycle.
    #[arg(long)]
    pub parameter: bool,
    /// Stuffing model.
    #[arg(long, value_enum, default_value_t = StuffingArg::Worst)]
    pub stuffing: StuffingArg,
    /// Print a JSON object (`load` is the bus load per cycle as a fraction).
    #[arg(long)]
    pub json: bool,
    /// Print the load table of docs/protocol.md instead.
    #[arg(long, conflicts_with_all = ["json", "frame"])]
    pub table: bool,
    /// Print the bit-by-field breakdown of one frame with this many data bytes instead.
    #[arg(long)]
    pub frame: Option<usize>,
}

/// Runs `hil bus`.
pub fn run(args: BusArgs) -> Result<()> {
    match args.command {
        BusCommand::Monitor(a) => run_monitor(&a),
        BusCommand::Load(a) => run_load(&a),
        BusCommand::Param(a) => run_param(&a),
        BusCommand::Dbc { joints, output } => {
            let text = dbc::generate(joints);
            match output {
                Some(p) => std::fs::write(&p, text).with_context(|| format!("writing {}", p.display())),
                None => {
                    print!("{text}");
                    Ok(())
                }
            }
        }
        BusCommand::Doc { write, check } => run_doc(write, check),
    }
}

fn run_param(a: &ParamArgs) -> Result<()> {
    use shared_model::wire::{ParamId, ParamOp, ParamRequest, ParamStatus};
    if !(1..=15).contains(&a.node) {
        bail!("node must be 1..=15, got {}", a.node);
    }
    let ids: Vec<ParamId> = match &a.param {
        Some(name) => vec![param::parse_param(name).with_context(|| {
            let names: Vec<&str> = ParamId::DEFINED.iter().map(|p| p.name).collect();
            format!("unknown parameter {name:?}; defined: {}", names.join(", "))
        })?],
        None => ParamId::DEFINED.iter().map(|p| p.id).collect(),
    };
    if a.value.is_some_and(|v| !v.is_finite()) {
        bail!("the value to write must be finite");
    }
    let mut bus = SocketCanTransport::open(&a.iface).with_context(|| format!("opening {}", a.iface))?;
    let timeout = Duration::from_millis(a.timeout_ms.max(1));
    let mut refused = 0;
    for (seq, id) in ids.into_iter().enumerate() {
        let req = ParamRequest {
            seq: seq as u8,
            op: if a.value.is_some() {
                ParamOp::Write
            } else {
                ParamOp::Read
            },
            param: id,
            value: a.value.unwrap_or(0.0),
        };
        let resp = param::request(&mut bus, a.node, &req, timeout)?;
        println!("{}", param::describe(&resp));
        if resp.status != ParamStatus::Ok {
            refused += 1;
        }
    }
    if a.save && refused == 0 {
        let req = ParamRequest {
            seq: 0xFF,
            op: ParamOp::Save,
            param: ParamId::NODE_ID,
            value: 0.0,
        };
        let resp = param::request(&mut bus, a.node, &req, timeout.max(Duration::from_secs(1)))?;
        match resp.status {
            ParamStatus::Ok => println!("saved (store sequence {})", resp.value),
            s => {
                println!("save: {}", s.name());
                refused += 1;
            }
        }
    }
    if refused > 0 {
        bail!("joint {} refused {refused} request(s)", a.node);
    }
    Ok(())
}

fn run_load(a: &LoadArgs) -> Result<()> {
    if a.table {
        print!("{}", report::load_table());
        return Ok(());
    }
    if !(1..=15).contains(&a.joints) {
        bail!("--joints must be 1..=15 (node ids 1..=15), got {}", a.joints);
    }
    if a.rate == 0 || a.nominal == 0 || a.data == 0 {
        bail!("--rate, --nominal and --data must be positive");
    }
    let rates = BitRates {
        nominal_bps: a.nominal,
        data_bps: a.data,
    };
    let stuffing = match a.stuffing {
        StuffingArg::Worst => Stuffing::WorstCase,
        StuffingArg::None => Stuffing::None,
    };
    if let Some(n) = a.frame {
        if n > 64 {
            bail!("--frame: a CAN FD frame carries at most 64 bytes, got {n}");
        }
        let f = frame_bits(n, true, stuffing);
        println!("{f:#?}");
        println!(
            "nominal bits {}, data-phase bits {}, total {} bits, {:.3} µs at {} / {} bit/s",
            f.nominal_bits(),
            f.data_phase_bits(),
            f.total_bits(),
            f.duration_ps(rates) as f64 / 1e6,
            a.nominal,
            a.data
        );
        return Ok(());
    }
    let spec = CycleSpec {
        joints: a.joints,
        gains: a.gains,
        heartbeat: a.heartbeat,
        parameter: a.parameter,
        emergency: false,
    };
    let frames = cycle_frames(&spec);
    let busy_us = cycle_duration_ps(&frames, rates, stuffing) as f64 / 1e6;
    let period_us = 1e6 / f64::from(a.rate);
    let load = busy_us / period_us;
    if a.json {
        let list: Vec<serde_json::Value> = frames
            .iter()
            .map(|f| {
                let us = frame_bits(usize::from(f.data_len), true, stuffing).duration_ps(rates) as f64 / 1e6;
                serde_json::json!({ "frame": f.label, "data_bytes": f.data_len, "count": f.count, "us_each": us })
            })
            .collect();
        let v = serde_json::json!({
            "joints": a.joints,
            "rate_hz": a.rate,
            "nominal_bps": a.nominal,
            "data_bps": a.data,
            "gains": a.gains,
            "heartbeat": a.heartbeat,
            "parameter": a.parameter,
            "stuffing": match a.stuffing { StuffingArg::Worst => "worst-case", StuffingArg::None => "none" },
            "cycle_us": period_us,
            "busy_us": busy_us,
            "load": load,
            "frames": list,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        for f in &frames {
            let us = frame_bits(usize::from(f.data_len), true, stuffing).duration_ps(rates) as f64 / 1e6;
            println!(
                "{:>3} × {:<15} {:>2} B  {:>7.1} µs each",
                f.count, f.label, f.data_len, us
            );
        }
        println!(
            "{} joints at {} Hz, {} / {} bit/s: {busy_us:.1} µs of {period_us:.0} µs = {:.1} % bus load",
            a.joints,
            a.rate,
            a.nominal,
            a.data,
            load * 100.0
        );
    }
    Ok(())
}

fn run_monitor(a: &MonitorArgs) -> Result<()> {
    let mut t = SocketCanTransport::open(&a.iface).with_context(|| format!("opening {}", a.iface))?;
    let rates = BitRates {
        nominal_bps: a.nominal,
        data_bps: a.data,
    };
    let mut validator = Validator::default();
    let start = Instant::now();
    let deadline = a.seconds.map(|s| start + Duration::from_secs_f64(s.max(0.0)));
    let mut t0 = None;
    let mut seen = 0u64;
    let mut stats = monitor::Stats::default();
    let mut window_start = Instant::now();
    loop {
        if a.count.is_some_and(|c| seen >= c) || deadline.is_some_and(|d| Instant::now() >= d) {
            break;
        }
        let wait = deadline.map_or(Duration::from_millis(200), |d| {
            d.saturating_duration_since(Instant::now())
                .min(Duration::from_millis(200))
        });
        if let Some(rx) = t.recv_timeout(wait)? {
            let t0 = *t0.get_or_insert(rx.timestamp_us);
            println!("{}", monitor::line(&mut validator, t0, &rx, a.raw));
            stats.add(&rx, rates);
            seen += 1;
        }
        if a.stats && window_start.elapsed() >= Duration::from_secs(1) {
            let us = u64::try_from(window_start.elapsed().as_micros()).unwrap_or(u64::MAX);
            let c = validator.counters();
            eprintln!(
                "# {} frames/s, bus load {:.1} % at {} / {} bit/s, accepted {}, rejected {} (unknown id {}, length {}, CRC {}, version {}, stale {}, field {})",
                stats.frames,
                stats.load(us) * 100.0,
                a.nominal,
                a.data,
                c.accepted,
                c.rejected(),
                c.unknown_id,
                c.bad_length,
                c.bad_crc,
                c.bad_version,
                c.stale,
                c.decode_error
            );
            if t.dropped() > 0 {
                eprintln!(
                    "# the kernel dropped {} frames this monitor did not read in time",
                    t.dropped()
                );
            }
            stats = monitor::Stats::default();
            window_start = Instant::now();
        }
    }
    // The frames the kernel dropped because this reader fell behind (its socket's receive queue
    // was full): the traffic shown is complete only if this is 0.
    eprintln!(
        "# {seen} frames shown; {} dropped by the kernel (the monitor did not keep up)",
        t.dropped()
    );
    Ok(())
}

/// Replaces each generated block of `text`; errors if a block's markers are missing.
pub fn update_doc(text: &str) -> Result<String> {
    let mut out = text.to_string();
    for (name, body) in report::doc_blocks() {
        let begin = format!("<!-- BEGIN generated: {name} -->");
        let end = format!("<!-- END generated: {name} -->");
        let (Some(a), Some(b)) = (out.find(&begin), out.find(&end)) else {
            bail!("missing markers for `{name}`");
        };
        if b < a {
            bail!("markers for `{name}` out of order");
        }
        out.replace_range(a..b + end.len(), &report::block(name, &body));
    }
    Ok(out)
}

fn run_doc(write: Option<PathBuf>, check: Option<PathBuf>) -> Result<()> {
    match (write, check) {
        (Some(p), _) => {
            let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
            std::fs::write(&p, update_doc(&text)?).with_context(|| format!("writing {}", p.display()))
        }
        (None, Some(p)) => {
            let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
            if update_doc(&text)? != text {
                bail!(
                    "{} is out of date: run `hil bus doc --write {}`",
                    p.display(),
                    p.display()
                );
            }
            Ok(())
        }
        (None, None) => {
            for (name, body) in report::doc_blocks() {
                println!("{}\n", report::block(name, &body));
            }
            Ok(())
        }
    }
}
