//! Solves the thesis' single-step scenarios (a)-(d) (`fixtures/plan/*.toml`) and the 20-obstacle
//! step (`fixtures/plan/twenty.toml`) with the second-order SQP and with the first-order
//! baseline, and prints t_f beside the independent CasADi + IPOPT reference.
//!
//! `cargo run --release -p twobot-plan --example scenarios [N]`

use twobot_plan::{PlanOptions, Scenario, plan};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args()
        .nth(1)
        .map(|v| v.parse())
        .transpose()?
        .unwrap_or(100);
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/plan");
    let cases = [
        ("a", Some(3.635)),
        ("b", Some(3.7235)),
        ("c", Some(4.657)),
        ("d", Some(4.813)),
        ("twenty", None),
    ];
    for second_order in [true, false] {
        println!(
            "{} (N = {n}):",
            if second_order {
                "second-order SQP"
            } else {
                "first-order baseline"
            }
        );
        for (name, reference) in cases {
            let s = Scenario::from_toml(&std::fs::read_to_string(format!("{root}/{name}.toml"))?)?;
            let o = PlanOptions {
                intervals: n,
                second_order,
                ..PlanOptions::default()
            };
            let p = plan(&s, &o)?;
            let versus = reference
                .map(|r: f64| format!(" (IPOPT {r}) {:+.3} %", 100.0 * (p.t_f / r - 1.0)))
                .unwrap_or_default();
            println!(
                "  ({name}) converged {} t_f {:.4} s{versus} | iterations {} | violation {:.1e} | clearance {:+.4} m ({}) | end error {:.1e} m | {:.0} ms",
                p.converged,
                p.t_f,
                p.iterations,
                p.max_violation,
                p.min_clearance_m,
                p.tightest,
                p.final_position_error_m,
                p.solve_ms,
            );
        }
    }
    Ok(())
}
