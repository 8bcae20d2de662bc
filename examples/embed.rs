//! Embedding radiant: build a scene, render with a progress callback that can cancel, write the
//! result. Run with `cargo run --release --example embed`.

use radiant::render::{render, Progress, RenderObserver, RenderSettings};
use radiant::scene::Scene;
use std::time::Duration;

/// Prints progress and cancels once the render has used two seconds.
struct StopAfter {
    budget: Duration,
    spent: Duration,
}

impl RenderObserver for StopAfter {
    fn started(&mut self, plan: &str) {
        println!("plan: {plan}");
    }
    fn progress(&mut self, p: &Progress) {
        self.spent = p.elapsed;
        println!("{} passes after {:.2} s", p.passes, p.elapsed.as_secs_f64());
    }
    fn cancelled(&self) -> bool {
        self.spent >= self.budget
    }
}

fn main() -> radiant::Result<()> {
    let scene = Scene::embedded("cornell-box")?;
    let settings = RenderSettings {
        spp: Some(4096),
        resolution: Some((128, 128)),
        ..Default::default()
    };
    let mut observer = StopAfter {
        budget: Duration::from_secs(2),
        spent: Duration::ZERO,
    };
    let output = render(&scene, &settings, &mut observer)?;
    let image = output.film.mean();
    println!(
        "{} passes, cancelled: {}, image mean {:?}",
        output.stats.passes,
        output.stats.cancelled,
        image.mean()
    );
    radiant::film::write_exr("embed.exr".as_ref(), &image, &output.metadata)
}
