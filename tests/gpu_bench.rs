//! The GPU benchmark code path on a tiny lattice (lavapipe in CI): rows are produced for
//! both precisions (f32 anchored and absolute) with positive rates and the table lists them. benches/gpu.rs and
//! benches/gpu-check.sh run the same function on real sizes.

use thinsheet::backend::gpu::{bench_gpu, bench_table, Precision};

#[test]
fn the_gpu_benchmark_runs_on_a_small_lattice() {
    let rows = bench_gpu(&[6], &[Precision::F32, Precision::F64], Some(100.0), 0.05, None)
        .unwrap_or_else(|e| panic!("GPU backend unavailable: {e}"));
    let table = bench_table(&rows, Some(100.0));
    print!("{table}");
    assert_eq!(rows.len(), 3);
    for r in &rows {
        println!("adapter: {}", r.adapter);
        assert_eq!(r.points, 127);
        assert!(r.evals_per_s > 0.0 && r.fire_iters_per_s > 0.0 && r.bytes_per_eval > 0);
        assert!(r.floor_s.unwrap() > 0.0);
    }
    assert!(table.contains("| f32 |") && table.contains("| f32 absolute |") && table.contains("| f64 |"));
    // The anchor's edge and point data: an anchored f32 evaluation moves more bytes.
    assert!(
        rows[0].bytes_per_eval > rows[1].bytes_per_eval,
        "anchored {} vs absolute {}",
        rows[0].bytes_per_eval,
        rows[1].bytes_per_eval
    );
}
