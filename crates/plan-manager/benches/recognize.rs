//! `recognize` on typical utterances: a request (found early or late in the tables) and
//! ordinary conversation (every rule tried, the common case). Run:
//! `cargo bench -p plan-manager --bench recognize`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use plan_manager::{Language, recognize};

fn bench(c: &mut Criterion) {
    let cases = [
        (
            "request_en",
            "pepper can you please turn the volume up",
            Language::En,
        ),
        (
            "request_late_en",
            "show me an exercise for the arms",
            Language::En,
        ),
        ("request_it", "che tempo fa domani a genova", Language::It),
        (
            "conversation_en",
            "i like to play football with my friends on sunday",
            Language::En,
        ),
        (
            "conversation_it",
            "mi piace molto andare al mare con la mia famiglia",
            Language::It,
        ),
    ];
    // Compile the rules outside the measurement.
    let _ = recognize("warm up", Language::En);
    for (name, text, language) in cases {
        c.bench_function(name, |b| b.iter(|| recognize(black_box(text), language)));
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
