//! Prints a scenario's layout in words: `cargo run -p arbornav-sim --example describe -- S1`.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    for name in std::env::args().skip(1) {
        let s = match arbornav_sim::Scenario::builtin(&name) {
            Ok(s) => s,
            Err(_) => arbornav_sim::Scenario::from_path(std::path::Path::new(&name))?,
        };
        println!("{}", s.describe());
        let r = arbornav_sim::reference_plan(&s);
        match r.plans.first() {
            Some(p) => println!(
                "Shortest plan ({} primitives, {:.1} s): {}",
                p.len(),
                p.cost_s,
                p.key()
            ),
            None if r.complete => println!("No plan of at most 10 primitives exists."),
            None => println!(
                "No plan found within the search budget ({} states).",
                r.expanded
            ),
        }
    }
    Ok(())
}
