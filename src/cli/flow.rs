//! `gazestab flow`: dense optical flow between two PNG frames (Farnebäck, OpenCV semantics).

use std::path::PathBuf;
use std::time::Instant;

use gazestab::flow::{
    rms_central, write_flo, Farneback, FarnebackParams, FlowField, GrayImage, Window,
};

/// Arguments of `gazestab flow`.
#[derive(Debug, clap::Args)]
pub struct FlowArgs {
    /// First frame (PNG; colour is converted to gray with OpenCV's weights).
    pub prev: PathBuf,
    /// Second frame (same size).
    pub next: PathBuf,
    /// Write the flow field to this Middlebury .flo file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Scale between pyramid levels, in (0, 1).
    #[arg(long, default_value_t = 0.5)]
    pub pyr_scale: f64,
    /// Pyramid levels besides the full-resolution one.
    #[arg(long, default_value_t = 3)]
    pub levels: u32,
    /// Averaging window size (px).
    #[arg(long, default_value_t = 15)]
    pub winsize: u32,
    /// Iterations per level.
    #[arg(long, default_value_t = 3)]
    pub iterations: u32,
    /// Half-width of the polynomial-expansion neighbourhood.
    #[arg(long, default_value_t = 5)]
    pub poly_n: u32,
    /// σ of the polynomial-expansion Gaussian.
    #[arg(long, default_value_t = 1.2)]
    pub poly_sigma: f64,
    /// Gaussian averaging window instead of a box (OPTFLOW_FARNEBACK_GAUSSIAN).
    #[arg(long)]
    pub gaussian: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Compute the flow this many times and report the median time (the first call also sizes
    /// the workspace, so timing a steady state needs a few).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub repeat: u32,
}

/// Runs `gazestab flow`.
pub fn run(args: FlowArgs) -> Result<(), String> {
    let params = FarnebackParams {
        pyr_scale: args.pyr_scale,
        levels: args.levels,
        winsize: args.winsize,
        iterations: args.iterations,
        poly_n: args.poly_n,
        poly_sigma: args.poly_sigma,
        window: if args.gaussian {
            Window::Gaussian
        } else {
            Window::Box
        },
        use_initial_flow: false,
    };
    let mut fb = Farneback::new(params).map_err(|e| e.to_string())?;
    let prev = GrayImage::load(&args.prev).map_err(|e| e.to_string())?;
    let next = GrayImage::load(&args.next).map_err(|e| e.to_string())?;
    let mut flow = FlowField::default();
    let mut times = Vec::with_capacity(args.repeat as usize);
    for _ in 0..args.repeat {
        let start = Instant::now();
        fb.calc(prev.view(), next.view(), &mut flow)
            .map_err(|e| format!("{} and {}: {e}", args.prev.display(), args.next.display()))?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    let first_ms = times[0];
    times.sort_by(f64::total_cmp);
    let elapsed_ms = times[times.len() / 2];
    if let Some(out) = &args.out {
        write_flo(out, &flow).map_err(|e| e.to_string())?;
    }
    let mean = flow.mean();
    let rms = rms_central(&flow);
    if args.json {
        let v = serde_json::json!({
            "prev": args.prev.display().to_string(),
            "next": args.next.display().to_string(),
            "width": flow.width(),
            "height": flow.height(),
            "mean_flow_px": [mean[0], mean[1]],
            "rms_central_px": rms,
            "elapsed_ms": elapsed_ms,
            "elapsed_first_ms": first_ms,
            "simd": gazestab::flow::simd_level(),
            "threads": rayon::current_num_threads(),
            "repeat": args.repeat,
            "out": args.out.as_ref().map(|p| p.display().to_string()),
            "params": {
                "pyr_scale": params.pyr_scale,
                "levels": params.levels,
                "winsize": params.winsize,
                "iterations": params.iterations,
                "poly_n": params.poly_n,
                "poly_sigma": params.poly_sigma,
                "gaussian": args.gaussian,
            },
        });
        println!("{v}");
    } else {
        println!(
            "flow {}×{}: mean ({:.4}, {:.4}) px/frame, RMS over the central window {:.4} px/frame, \
             {:.2} ms{} [{} kernels, {} threads]",
            flow.width(),
            flow.height(),
            mean[0],
            mean[1],
            rms,
            elapsed_ms,
            if args.repeat > 1 {
                format!(" (median of {}; first {first_ms:.2} ms)", args.repeat)
            } else {
                String::new()
            },
            gazestab::flow::simd_level(),
            rayon::current_num_threads()
        );
        if let Some(out) = &args.out {
            println!("wrote {}", out.display());
        }
    }
    Ok(())
}
