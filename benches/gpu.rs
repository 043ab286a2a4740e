//! GPU benchmark (harness = false): evaluations/s and FIRE iterations/s for d-cone lattices,
//! f32 and f64, beside the memory floor of one evaluation; then one multigrid V-cycle on the
//! host and on the device, beside its memory floor.
//!
//!   cargo bench --bench gpu -- [--points 10k,68k,270k,1M] [--precision f32,f64]
//!                              [--bandwidth GB/s] [--budget seconds] [--adapter NAME]
//!                              [--out FILE]
//!
//! Defaults: points 10k,68k (lavapipe-sized; pass the large sizes on a real GPU), both
//! precisions, bandwidth from THINSHEET_BANDWIDTH_GBS (e.g. 3350 for an H100 SXM), budget
//! 1 s per measurement, table to target/gpu-bench.md. Sizes ending in k or M are points
//! (the nearest hexagonal lattice of 3n(n+1)+1 points is used). The adapter follows
//! WGPU_BACKEND / WGPU_ADAPTER_NAME like every GPU path.

use thinsheet::backend::gpu::{bench_gpu, bench_multigrid, bench_table, multigrid_table, parse_precision, Precision};

fn rings_for(points: f64) -> usize {
    // 3n² + 3n + 1 = N
    (((12.0 * points - 3.0).sqrt() - 3.0) / 6.0).round().max(1.0) as usize
}

fn parse_points(s: &str) -> f64 {
    let s = s.trim();
    let (num, mult) = match s.chars().last() {
        Some('k') | Some('K') => (&s[..s.len() - 1], 1e3),
        Some('M') | Some('m') => (&s[..s.len() - 1], 1e6),
        _ => (s, 1.0),
    };
    num.parse::<f64>().unwrap_or_else(|_| panic!("bad size `{s}`")) * mult
}

fn main() {
    run(std::env::args().skip(1).collect());
}

pub fn run(args: Vec<String>) {
    let get = |k: &str| args.iter().position(|a| a == k).and_then(|i| args.get(i + 1)).cloned();
    let points = get("--points").unwrap_or_else(|| "10k,68k".into());
    let rings: Vec<usize> = points.split(',').map(|s| rings_for(parse_points(s))).collect();
    let precisions: Vec<Precision> = get("--precision")
        .unwrap_or_else(|| "f32,f64".into())
        .split(',')
        .map(|s| parse_precision(s).unwrap_or_else(|| panic!("bad precision `{s}`")))
        .collect();
    let bandwidth = get("--bandwidth")
        .or_else(|| std::env::var("THINSHEET_BANDWIDTH_GBS").ok())
        .map(|s| s.parse::<f64>().unwrap_or_else(|_| panic!("bad bandwidth `{s}`")));
    let budget = get("--budget").map(|s| s.parse::<f64>().expect("budget in seconds")).unwrap_or(1.0);
    let out = get("--out").unwrap_or_else(|| "target/gpu-bench.md".into());
    let adapter = get("--adapter");
    let rows = match bench_gpu(&rings, &precisions, bandwidth, budget, adapter) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("gpu bench: {e}");
            std::process::exit(1);
        }
    };
    let mut table = bench_table(&rows, bandwidth);
    table.push_str(&format!(
        "\nFloor: bytes one evaluation must move (every array read or written once per pass) ÷ bandwidth{}.\n",
        bandwidth
            .map(|b| format!(" ({b} GB/s)"))
            .unwrap_or_else(|| " (not given: --bandwidth or THINSHEET_BANDWIDTH_GBS)".into())
    ));
    match bench_multigrid(&rings, &precisions, bandwidth, budget, get("--adapter")) {
        Ok(rows) => {
            table.push_str(
                "\nThe multigrid preconditioner, one V-cycle (default parameters) on the Gauss–Newton Hessian:\n\n",
            );
            table.push_str(&multigrid_table(&rows, bandwidth));
            table.push_str("\nFloor: bytes one application must move (every operator, transfer and vector each operation touches, once) ÷ bandwidth.\n");
        }
        Err(e) => table.push_str(&format!("\nmultigrid: not run: {e}\n")),
    }
    print!("{table}");
    if let Some(dir) = std::path::Path::new(&out).parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    std::fs::write(&out, &table).unwrap_or_else(|e| panic!("{out}: {e}"));
    println!("table written to {out}");
}
