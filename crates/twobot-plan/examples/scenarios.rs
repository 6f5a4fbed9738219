//! Solves the thesis' single-step scenarios (a)-(d) (`fixtures/plan/*.toml`) and prints t_f
//! beside the independent CasADi + IPOPT reference.
//!
//! `cargo run --release -p twobot-plan --example scenarios`

use twobot_plan::{PlanOptions, Scenario, plan};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/plan");
    for (name, reference) in [("a", 3.635), ("b", 3.7235), ("c", 4.657), ("d", 4.813)] {
        let s = Scenario::from_toml(&std::fs::read_to_string(format!("{root}/{name}.toml"))?)?;
        let p = plan(&s, &PlanOptions::default())?;
        println!(
            "({name}) converged {} t_f {:.4} s (IPOPT {reference}) {:+.2} % | iterations {} | violation {:.1e} | clearance {:+.4} m ({}) | end error {:.1e} m | {:.0} ms | candidates {:?}",
            p.converged,
            p.t_f,
            100.0 * (p.t_f / reference - 1.0),
            p.iterations,
            p.max_violation,
            p.min_clearance_m,
            p.tightest,
            p.final_position_error_m,
            p.solve_ms,
            p.candidate_t_f
        );
    }
    Ok(())
}
