use speech::audio::{Audio, load_wav};
use speech::encoder::preprocess::{VadConfig, preprocess_wav_with};
use speech::perturb::{NoiseKind, Perturbation, Rng};
fn rec(d: usize, s: &str, i: usize) -> Vec<f32> {
    let p = format!("/work/shared/data/fsdd/recordings/{d}_{s}_{i}.wav");
    load_wav(&std::fs::read(p).unwrap()).unwrap().samples
}
fn main() {
    let mut rng = Rng::new(3);
    for s in ["george", "jackson", "nicolas", "theo"] {
        let mut raw = Vec::new();
        let mut gapped = Vec::new();
        let mut speech = 0.0;
        'f: for i in 5..50 {
            for d in 0..10 {
                let r = rec(d, s, i);
                speech += r.len() as f64 / 8000.0;
                gapped.extend(vec![0.0f32; (rng.range(0.1, 0.3) * 8000.0) as usize]);
                gapped.extend(&r);
                raw.extend(r);
                if speech >= 20.0 {
                    break 'f;
                }
            }
        }
        let pink = Perturbation {
            gain_db: 0.0,
            noise: Some((NoiseKind::Pink, 30.0)),
            rt60: None,
        }
        .apply(&gapped, 8000, &[], 5);
        let pink20 = Perturbation {
            gain_db: -12.0,
            noise: Some((NoiseKind::White, 20.0)),
            rt60: None,
        }
        .apply(&gapped, 8000, &[], 5);
        let mut line = format!("{s} speech {speech:.1}:");
        for (bp, af) in [(35.0, 3.0), (45.0, 3.0), (60.0, 3.0), (60.0, 1.0)] {
            let v = VadConfig {
                below_loud_db: bp,
                above_floor_db: af,
                ..VadConfig::default()
            };
            let k = |x: &Vec<f32>| {
                let (_, r) = preprocess_wav_with(&Audio::new(x.clone(), 8000), &v);
                format!("{:.1}/{:.0}dB", r.speech_seconds, r.snr_db)
            };
            line += &format!(
                " | bp{bp} af{af}: raw {} gaps {} pink30 {} white20 {}",
                k(&raw),
                k(&gapped),
                k(&pink),
                k(&pink20)
            );
        }
        println!("{line}");
    }
}
