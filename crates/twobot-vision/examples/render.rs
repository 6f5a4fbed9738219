//! Writes one seeded synthetic frame and its ground truth:
//! `cargo run -p twobot-vision --example render -- easy|medium|hard|none INDEX SEED OUT.png`.
use twobot_vision::synth::{Difficulty, random_scene, render};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [class, index, seed, out] = args.as_slice() else {
        return Err("usage: render easy|medium|hard|none INDEX SEED OUT.png".into());
    };
    let d = match class.as_str() {
        "easy" => Difficulty::Easy,
        "medium" => Difficulty::Medium,
        "hard" => Difficulty::Hard,
        "none" => Difficulty::NoTarget,
        other => return Err(format!("unknown class {other}").into()),
    };
    let scene = random_scene(d, index.parse()?, seed.parse()?);
    let (img, truth) = render(&scene)?;
    img.save(out)?;
    println!("{truth:?}");
    Ok(())
}
