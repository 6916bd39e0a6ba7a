//! Prints what the robot sees from a pose in a scenario: `cargo run -p arbornav-sim --example visibility -- S2 [x y yaw_deg]`.

use arbornav_core::{ObjectId, RobotState, Vec3};
use arbornav_sim::{Perception, Scenario, World};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map(String::as_str).unwrap_or("S1");
    let scenario = match Scenario::builtin(name) {
        Ok(s) => s,
        Err(_) => Scenario::from_path(std::path::Path::new(name))?,
    };
    let mut world = World::new(&scenario);
    if args.len() >= 4 {
        let x: f64 = args[1].parse()?;
        let y: f64 = args[2].parse()?;
        let yaw: f64 = args[3].parse::<f64>()?.to_radians();
        let on = args.get(4).map(|s| ObjectId::new(s.as_str()));
        let z = on
            .as_ref()
            .and_then(|id| world.object(id))
            .map(|o| o.top_m())
            .unwrap_or(0.0);
        world.set_robot(RobotState {
            position_m: Vec3::new(x, y, z),
            yaw_rad: yaw,
            standing_on: on,
        });
    }
    let mut perception = Perception::new(&scenario, 1);
    let obs = perception.observe(&world, 0, 0.0);
    println!(
        "robot at ({:.2}, {:.2}, {:.2}) yaw {:.0} deg",
        obs.robot.position_m.x,
        obs.robot.position_m.y,
        obs.robot.position_m.z,
        obs.robot.yaw_rad.to_degrees()
    );
    for s in perception.visible(&world) {
        println!(
            "  sees {:<14} from {:.2} m ({} samples)",
            s.id.as_str(),
            s.distance_m,
            s.visible_samples
        );
    }
    for o in world.objects() {
        if !perception.knows(&o.id) {
            println!("  hidden {}", o.id);
        }
    }
    Ok(())
}
