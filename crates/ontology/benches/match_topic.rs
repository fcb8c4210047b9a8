//! `cargo bench -p ontology`: the per-turn queries on the shipped ontology (match_topic on a
//! typical 20-word sentence, answer classification, distance).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use ontology::{Language, Ontology};

fn bench(c: &mut Criterion) {
    let ontology = match Ontology::shipped() {
        Ok(o) => o,
        Err(e) => panic!("the shipped ontology does not load: {e}"),
    };
    let english = "yesterday after school my friends and i played football in the park and then we ate pizza at home";
    let italian = "ieri dopo la scuola con i miei amici abbiamo giocato a calcio al parco e poi abbiamo mangiato la pizza";
    let none = "well i am not really sure what to say about that one but thank you for asking me anyway okay";
    c.bench_function("match_topic en 20 words", |b| {
        b.iter(|| ontology.match_topic(black_box(english), Language::En))
    });
    c.bench_function("match_topic it 20 words", |b| {
        b.iter(|| ontology.match_topic(black_box(italian), Language::It))
    });
    c.bench_function("match_topic no match (both languages) 20 words", |b| {
        b.iter(|| ontology.match_topic(black_box(none), Language::En))
    });
    c.bench_function("classify_answer", |b| {
        b.iter(|| ontology.classify_answer(black_box("no i do not really like it"), Language::En))
    });
    c.bench_function("distance", |b| {
        b.iter(|| ontology.distance(black_box("Football"), black_box("Pizza")))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
