//! `lobes eval --dirs --gpu` writes what the CPU path writes, to float32 agreement (the GPU
//! agreement itself is tested in crates/lobes-gpu/tests/agreement.rs).

mod common;
use common::{lobes, ok, scratch};

/// A CSV of pairs: a few ordinary ones, a mirror pair, and one below the horizon.
const PAIRS: &str = "wi_x,wi_y,wi_z,wo_x,wo_y,wo_z
0.3,0.2,0.9,-0.1,0.4,0.8
0.6,-0.1,0.5,-0.6,0.1,0.5
0,0,1,0.7,0,0.7
0.2,0.3,-0.5,0.1,0.1,0.9
";

fn rows(path: &std::path::Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines().skip(1).map(|l| l.split(',').map(|v| v.trim().parse().unwrap()).collect()).collect()
}

#[test]
fn gpu_flag_gives_the_cpu_values() {
    let dir = scratch("gpu");
    let pairs = dir.join("pairs.csv");
    std::fs::write(&pairs, PAIRS).unwrap();
    for material in ["brushed_aluminium", "brown_fur"] {
        for cosine in [false, true] {
            let (cpu, gpu) = (dir.join("cpu.csv"), dir.join("gpu.csv"));
            let mut args = vec!["eval", material, "--dirs", pairs.to_str().unwrap()];
            if cosine {
                args.push("--cosine");
            }
            ok(&lobes(&[&args[..], &["-o", cpu.to_str().unwrap()]].concat()));
            ok(&lobes(&[&args[..], &["-o", gpu.to_str().unwrap(), "--gpu"]].concat()));
            let (c, g) = (rows(&cpu), rows(&gpu));
            assert_eq!(c.len(), 4);
            assert_eq!(c.len(), g.len());
            for (k, (c, g)) in c.iter().zip(&g).enumerate() {
                for ch in 0..3 {
                    let tol = 1e-4 * c[ch].abs().max(1e-2);
                    assert!((c[ch] - g[ch]).abs() <= tol, "{material} row {k}: cpu {c:?}, gpu {g:?}");
                }
            }
            assert_eq!(g[3], vec![0.0; 3], "below the horizon");
            assert!(c[0][0] > 0.0);
        }
    }
}

#[test]
fn gpu_flag_needs_a_pairs_file() {
    let out = lobes(&["eval", "brushed_aluminium", "--wi", "0,0,1", "--wo", "0,0,1", "--gpu"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--dirs"), "{}", String::from_utf8_lossy(&out.stderr));
}
