//! Validates scenario files and prints every problem: `cargo run -p arbornav-sim --example check_scenario -- FILE...`.

fn main() {
    let mut failed = false;
    for path in std::env::args().skip(1) {
        match arbornav_sim::Scenario::from_path(std::path::Path::new(&path)) {
            Ok(s) => println!("{path}: ok ({}, {} objects)", s.name, s.objects.len()),
            Err(e) => {
                failed = true;
                println!("{e}");
            }
        }
        println!("---");
    }
    if failed {
        std::process::exit(1);
    }
}
