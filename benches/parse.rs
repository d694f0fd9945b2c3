//! Parser benchmarks (`cargo bench --bench parse`): a megabyte of input in the shapes that
//! could make a parser slow (one long function body, statements outside any function, a
//! bad statement on every line, single tokens of a megabyte). `tests/parser.rs` checks what
//! these inputs parse to; how long they take is measured here, not asserted there.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use shadecut::lang::parser::parse;

fn inputs() -> Vec<(&'static str, String)> {
    let mb = 1usize << 20;
    let line = "    x = x + 1;\n";
    vec![
        ("function_body", format!("void t() {{\n{}}}\n", line.repeat(mb / line.len()))),
        ("top_level_statements", "x = x + 1;\n".repeat(mb / 11)),
        ("bad_statements", format!("void t() {{\n{}}}\n", "    x = $;\n".repeat(mb / 11))),
        ("long_comment", format!("void t() {{ /*{}*/ }}", "x".repeat(mb))),
        ("long_string", format!("void t() {{ x = \"{}\"; }}", "x".repeat(mb))),
        ("long_name", format!("void t() {{ {} = 1; }}", "x".repeat(mb))),
        ("long_number", format!("void t() {{ x = {}; }}", "9".repeat(mb))),
    ]
}

fn bench_parse(c: &mut Criterion) {
    let mut g = c.benchmark_group("parse_1mb");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    for (name, src) in inputs() {
        g.throughput(Throughput::Bytes(src.len() as u64));
        g.bench_function(name, |b| b.iter(|| black_box(parse(black_box(&src)))));
    }
    g.finish();
}

criterion_group!(benches, bench_parse);
criterion_main!(benches);
