//! Criterion benchmarks of the batch evaluator: the same work as `lobes bench` (random pairs on
//! the upper hemisphere, one representative material per model), at 2^20 pairs per iteration; and
//! `eval_rows` on the same pairs as (N, 3) float32 tables (what Python's `Material.eval` runs).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lobes::Material;
use lobes::batch::{Rows, SoaVec, eval_batch, eval_rows};
use lobes::rng::Rng;

const PAIRS: usize = 1 << 20;

fn pairs() -> (SoaVec, SoaVec) {
    let mut rng = Rng::new(1);
    let mut draw = || SoaVec::from_vecs(&(0..PAIRS).map(|_| rng.hemisphere()).collect::<Vec<_>>());
    (draw(), draw())
}

fn batch_eval(c: &mut Criterion) {
    let (wi, wo) = pairs();
    let mut out = SoaVec::zeros(PAIRS);
    let mut group = c.benchmark_group("batch_eval");
    group.throughput(Throughput::Elements(PAIRS as u64));
    group.sample_size(20);
    for &name in lobes::presets::REPRESENTATIVE {
        let m = Material::from_source(name).expect("shipped preset");
        group.bench_function(name, |b| b.iter(|| eval_batch(&m, wi.view(), wo.view(), out.view_mut(), false)));
    }
    group.finish();
}

fn rows_eval(c: &mut Criterion) {
    let (wi, wo) = pairs();
    let table = |s: &SoaVec| (0..PAIRS).flat_map(|k| s.get(k).to_array()).collect::<Vec<f32>>();
    let (wi, wo) = (table(&wi), table(&wo));
    let mut out = vec![0f32; 3 * PAIRS];
    let mut group = c.benchmark_group("rows_eval");
    group.throughput(Throughput::Elements(PAIRS as u64));
    group.sample_size(20);
    for &name in lobes::presets::REPRESENTATIVE {
        let m = Material::from_source(name).expect("shipped preset");
        let rows = |t| Rows { data: t, stride: 3, offset: 0 };
        group.bench_function(name, |b| {
            b.iter(|| eval_rows(&m, rows(&wi[..]), rows(&wo[..]), false, &mut out).expect("unit directions"))
        });
    }
    group.finish();
}

criterion_group!(benches, batch_eval, rows_eval);
criterion_main!(benches);
