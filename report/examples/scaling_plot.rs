//! Draws the scaling plot of `scripts/study/scaling.sh`: each figure of its CSV relative to its value
//! at the smallest swarm, against the number of agents (log-2 axis).
//!
//! `cargo run --release -p report --example scaling_plot -- scaling.csv scaling.svg`

use report::chart::{LineChart, ReferenceLine, Series, XScale};

/// The CSV columns drawn, with their legend text and colour.
const FIGURES: [(&str, &str, &str); 3] = [
    (
        "rx_per_agent_per_sim_s",
        "messages received / agent / sim s",
        "#1f77b4",
    ),
    (
        "wall_ms_per_sim_s_per_agent",
        "wall time / sim s / agent",
        "#d62728",
    ),
    (
        "peak_rss_mb_per_agent_mean",
        "peak memory / agent process",
        "#2ca02c",
    ),
];

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [csv, svg] = args.as_slice() else {
        return Err("usage: scaling_plot SCALING.csv OUT.svg".into());
    };
    let text = std::fs::read_to_string(csv).map_err(|e| format!("{csv}: {e}"))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or(format!("{csv}: empty"))?.split(',').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or(format!("{csv}: no column {name}"))
    };
    let agents_at = column("agents")?;
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let mut chart = LineChart::new(
        "Scaling: figures relative to the smallest swarm (lockstep, 2 vCPU)",
        "agents",
        "relative to the smallest swarm",
    );
    chart.x_scale = XScale::Log2;
    chart.y_from_zero = true;
    for (name, label, colour) in FIGURES {
        let at = column(name)?;
        let points: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| Some((r.get(agents_at)?.parse().ok()?, r.get(at)?.parse().ok()?)))
            .collect();
        let Some(&(_, base)) = points.first() else {
            continue;
        };
        let relative = points.iter().map(|&(n, v)| (n, v / base)).collect();
        chart.series.push(Series::line(label, colour, relative));
    }
    chart.references.push(ReferenceLine {
        label: "acceptance for messages: 1.5×".into(),
        y: 1.5,
        colour: "#888".into(),
    });
    std::fs::write(svg, chart.render()).map_err(|e| format!("{svg}: {e}"))?;
    println!("wrote {svg}");
    Ok(())
}
