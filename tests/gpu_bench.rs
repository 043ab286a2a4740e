//! The GPU benchmark code path on a tiny lattice (lavapipe in CI): rows are produced for
//! both precisions (f32 anchored and absolute) with positive rates and the table lists them. benches/gpu.rs and
//! benches/gpu-check.sh run the same function on real sizes.

use thinsheet::backend::gpu::{bench_gpu, bench_multigrid, bench_table, multigrid_table, Precision};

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

#[test]
fn the_multigrid_benchmark_runs_on_a_small_lattice() {
    // 40 rings (4,921 points): two levels (40 and 20 rings) under the default coarse size.
    let rows = bench_multigrid(&[40], &[Precision::F32, Precision::F64], Some(100.0), 0.05, None)
        .unwrap_or_else(|e| panic!("GPU backend unavailable: {e}"));
    print!("{}", multigrid_table(&rows, Some(100.0)));
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert_eq!(r.points, 4921);
        assert!(r.levels == 2 && r.host_s > 0.0 && r.device_s > 0.0 && r.effective_gbs > 0.0);
        assert!(r.floor_s.unwrap() > 0.0);
    }
    // f64 moves more bytes than f32: the operators are reals of either size.
    assert!(
        rows[1].bytes_per_apply > rows[0].bytes_per_apply,
        "{} vs {}",
        rows[1].bytes_per_apply,
        rows[0].bytes_per_apply
    );
}
