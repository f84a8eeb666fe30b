//! The bus timeline of the in-process world's CAN FD bus model: every frame's start and end
//! (`bus_timeline.csv`) and a plot of the cycles laid over each other, time from SYNC's start of
//! frame (`bus_timeline.png`): where each frame sits in the cycle, against the protocol's phase 0
//! (70 µs) and the master's task start (700 µs). A recorder may look at identifiers (it names the
//! frames); it acts on none.

use std::io::Write;
use std::path::Path;

use plotters::prelude::*;
use shared_model::wire::MessageId;
use shared_model::wire::schedule::{PHASE0_OFFSET_US, TASK_START_US};

use super::plots::register_font;
use crate::bus::model::{BusEvent, Outcome};

/// The frame's name for the timeline.
pub fn label(id: u32, extended: bool) -> String {
    if extended {
        return format!("ext {id:08X}");
    }
    match u16::try_from(id).ok().and_then(MessageId::from_raw) {
        Some(MessageId::Sync) => "SYNC".into(),
        Some(MessageId::Command(g)) => format!("COMMAND {g}"),
        Some(MessageId::Gains(g)) => format!("GAINS {g}"),
        Some(MessageId::State(n)) => format!("STATE {n}"),
        Some(MessageId::Emergency(n)) => format!("EMCY {n}"),
        Some(MessageId::Heartbeat(n)) => format!("HEARTBEAT {n}"),
        Some(MessageId::ParamRequest(n)) => format!("PARAM REQ {n}"),
        Some(MessageId::ParamResponse(n)) => format!("PARAM RESP {n}"),
        None => format!("{id:03X}"),
    }
}

/// The events with their cycle and their times from that cycle's SYNC (ns): (cycle index,
/// event, start, end); events before the first SYNC are left out.
pub fn per_cycle(events: &[BusEvent]) -> Vec<(usize, BusEvent, u64, u64)> {
    let mut out = Vec::new();
    let mut cycle_start: Option<(usize, u64)> = None;
    let mut n = 0usize;
    for e in events {
        if u16::try_from(e.id).ok().and_then(MessageId::from_raw) == Some(MessageId::Sync) {
            cycle_start = Some((n, e.sof_ns));
            n += 1;
        }
        if let Some((c, s)) = cycle_start {
            out.push((c, *e, e.sof_ns.saturating_sub(s), e.end_ns.saturating_sub(s)));
        }
    }
    out
}

/// Writes `bus_timeline.csv`: one row per frame.
pub fn write_csv(path: &Path, events: &[BusEvent]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        f,
        "cycle,frame,id,len,controller,sof_us,end_us,from_sync_start_us,from_sync_end_us,outcome,beat"
    )?;
    for (c, e, a, b) in per_cycle(events) {
        writeln!(
            f,
            "{c},{},{:X},{},{},{:.3},{:.3},{:.3},{:.3},{:?},{}",
            label(e.id, false),
            e.id,
            e.len,
            e.from,
            e.sof_ns as f64 / 1e3,
            e.end_ns as f64 / 1e3,
            a as f64 / 1e3,
            b as f64 / 1e3,
            e.outcome,
            e.beaten.count_ones()
        )?;
    }
    Ok(())
}

/// Plots the cycles laid over each other: one row per frame, time from SYNC's start (µs).
pub fn plot(path: &Path, events: &[BusEvent], title: &str) -> Result<(), String> {
    register_font();
    let rows = per_cycle(events);
    let mut labels: Vec<(u32, String)> = rows.iter().map(|(_, e, _, _)| (e.id, label(e.id, false))).collect();
    labels.sort_by_key(|(id, _)| *id);
    labels.dedup_by_key(|(id, _)| *id);
    let n = labels.len().max(1);
    let root = BitMapBackend::new(path, (1000, 80 + 28 * n as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut c = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(110)
        .build_cartesian_2d(0f64..1000f64, -0.5f64..n as f64 - 0.5)
        .map_err(|e| e.to_string())?;
    let names: Vec<String> = labels.iter().map(|(_, l)| l.clone()).collect();
    c.configure_mesh()
        .x_desc("µs from SYNC's start of frame")
        .y_labels(n)
        .y_label_formatter(&|y| {
            let i = y.round();
            if i >= 0.0 && (i as usize) < names.len() && (*y - i).abs() < 0.01 {
                names[i as usize].clone()
            } else {
                String::new()
            }
        })
        .label_style(("sans-serif", 13))
        .disable_y_mesh()
        .draw()
        .map_err(|e| e.to_string())?;
    for (_, e, a, b) in &rows {
        let Some(row) = labels.iter().position(|(id, _)| *id == e.id) else {
            continue;
        };
        let color = if e.outcome == Outcome::Error { RED } else { BLUE };
        let (x0, x1) = (*a as f64 / 1e3, *b as f64 / 1e3);
        c.draw_series(std::iter::once(Rectangle::new(
            [(x0, row as f64 - 0.35), (x1.max(x0 + 0.5), row as f64 + 0.35)],
            color.mix(0.15).filled(),
        )))
        .map_err(|e| e.to_string())?;
    }
    for (x, name) in [
        (f64::from(PHASE0_OFFSET_US), "phase 0"),
        (f64::from(TASK_START_US), "task start"),
    ] {
        c.draw_series(LineSeries::new([(x, -0.5), (x, n as f64 - 0.5)], BLACK.stroke_width(1)))
            .map_err(|e| e.to_string())?
            .label(name);
    }
    root.present().map_err(|e| e.to_string())
}
