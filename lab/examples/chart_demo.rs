//! Writes a demo speed-against-accuracy chart to `target/chart-demo.{csv,svg,png}`.
//!
//! The numbers are made up but shaped like a real sweep: unfiltered sampling whose
//! error falls as 1/sqrt(spp) while time grows linearly, a few filters on one sample,
//! and filters on four samples.
//!
//! ```text
//! cargo run -p quadraster-lab --example chart_demo
//! ```

use quadraster_lab::chart::{Chart, ChartPoint};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut chart = Chart::new("Sponza 1280x720: error against time per frame");
    chart.x_label = "time per frame (ms, log)".into();
    chart.y_label = "RMSE vs reference (log)".into();
    chart.footnote =
        "Demo data. Machine: 2-core x86_64, release build, mean of 20 frames; reference: 4096 spp."
            .into();
    chart.log_x = true;
    chart.log_y = true;

    let base_ms = 2.1;
    for spp in [1u32, 2, 4, 8, 16, 32, 64, 128, 256] {
        let n = f64::from(spp);
        chart.points.push(ChartPoint::new(
            format!("{spp} spp"),
            "unfiltered N spp",
            0.4 + base_ms * n,
            0.118 / n.sqrt(),
        ));
    }
    for (name, extra_ms, err) in [
        ("box 3x3", 0.6, 0.071),
        ("gauss 5x5", 1.1, 0.058),
        ("bilateral 5x5", 2.9, 0.041),
        ("a-trous, 3 passes", 4.8, 0.032),
    ] {
        chart
            .points
            .push(ChartPoint::new(name, "filtered 1 spp", 2.5 + extra_ms, err));
    }
    for (name, extra_ms, err) in [
        ("box 3x3 + 4 spp", 0.6, 0.036),
        ("bilateral 5x5 + 4 spp", 2.9, 0.021),
        ("a-trous + 4 spp", 4.8, 0.016),
    ] {
        chart.points.push(ChartPoint::new(
            name,
            "filtered + 4 spp",
            8.8 + extra_ms,
            err,
        ));
    }

    let files = chart.write("target/chart-demo")?;
    for f in files {
        println!("wrote {}", f.display());
    }
    Ok(())
}
