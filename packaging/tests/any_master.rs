//! The controller owns its sample grid: the stepping patterns of other tools' masters, played by this
//! master through the C ABI of the packaged FMUs, against the exact-grid run.

mod common;

use common::{column, open, run};
use cosim_master::{Backend, Clock, Options, Simulation, Trace};

fn grid_run(stop: f64) -> Trace {
    run(Backend::Fmi, &["fosmc_stc", "disturbance"], |o| o.stop = Some(stop))
}

/// Without a stop time the controller designs its memory for `memory_horizon` samples instead of the
/// experiment's length: a different design within the same tolerance.
fn grid_run_without_stop_time(stop: f64) -> Trace {
    run(Backend::Fmi, &["fosmc_stc", "disturbance"], |o| {
        o.stop = Some(stop);
        o.announce_stop = false;
    })
}

/// e at the communication points of `trace` nearest each point of the exact grid.
fn max_error_difference(trace: &Trace, exact: &Trace) -> f64 {
    let (t, e) = (column(trace, "time"), column(trace, "e_x"));
    let (t0, e0) = (column(exact, "time"), column(exact, "e_x"));
    let mut worst: f64 = 0.0;
    let mut j = 0;
    for k in 0..t0.len() {
        while j + 1 < t.len() && (t[j + 1] - t0[k]).abs() < (t[j] - t0[k]).abs() {
            j += 1;
        }
        worst = worst.max((e[j] - e0[k]).abs());
    }
    worst
}

/// The memory designed for `memory_horizon` samples (no stop time announced) instead of the experiment's
/// length is another design within the same tolerance: it moves e, but only at the tolerance's scale.
#[test]
fn a_run_without_stop_time_differs_only_by_its_memory_design() {
    let stop = 5.0;
    let difference = max_error_difference(&grid_run_without_stop_time(stop), &grid_run(stop));
    eprintln!("without a stop time: max |delta e| = {difference:e} over T = {stop}");
    // Measured 4e-8: two SoE designs of the same 1e-9 weight tolerance, carried by du/de of order 1e8
    // through the loop; different designs, so not zero.
    assert!(difference > 0.0 && difference < 1e-7, "{difference:e}");
}

/// OMSimulator's fixed-step master: t += h, the last step clamped to the stop time (9.4e-14 at stop 1,
/// 9.99999983e-5 at stop 5), and no stop time announced. Every run completes and equals the exact-grid
/// run without a stop time to 1e-9 in e.
#[test]
fn a_summing_master_with_a_clamped_last_step_matches_the_grid() {
    for stop in [0.5, 1.0, 2.0, 5.0, 10.0] {
        let summed = run(Backend::Fmi, &["fosmc_stc", "disturbance"], |o| {
            o.stop = Some(stop);
            o.clock = Clock::Summed;
            o.announce_stop = false;
        });
        let exact = grid_run_without_stop_time(stop);
        let t = column(&summed, "time");
        assert_eq!(*t.last().unwrap(), stop, "the run reaches the stop time");
        let last_step = t[t.len() - 1] - t[t.len() - 2];
        assert!(summed.diverged_at.is_none());
        let difference = max_error_difference(&summed, &exact);
        eprintln!("summed, stop {stop}: max |delta e| = {difference:e}, last step {last_step:e}");
        // Measured 2.3e-13 to 1.5e-11 (the sum of 1e5 steps drifts from k h, and the law is sensitive to
        // where it samples); a sample taken off the grid moves e by more than 1e-6.
        assert!(difference <= 1e-9, "stop {stop}: max |delta e| = {difference:e} (last step {last_step:e})");
    }
}

/// Half the period: two communication steps per sample, u held over both halves: the same zero-order
/// hold as one step, up to the rounding of two half-step maps against one (3e-14 in e after the first
/// sample), which the law's sensitivity (du/de of order 1e8: alpha h^-(mu-2) / h) carries into the loop.
#[test]
fn steps_of_half_the_period_sample_once_per_period() {
    let half = run(Backend::Fmi, &["fosmc_stc", "disturbance"], |o| {
        o.stop = Some(1.0);
        o.clock = Clock::Steps(vec![5e-5]);
    });
    let (t, u) = (column(&half, "time"), column(&half, "u_x"));
    assert_eq!(*t.last().unwrap(), 1.0);
    let mut held = 0;
    for k in 1..t.len() {
        let periods = t[k] / 1e-4;
        if (periods - periods.round()).abs() > 0.01 {
            assert_eq!(u[k].to_bits(), u[k - 1].to_bits(), "u holds between grid instants (t = {})", t[k]);
            held += 1;
        }
    }
    assert_eq!(held, 10_000, "every other point lies between grid instants");
    let difference = max_error_difference(&half, &grid_run(1.0));
    eprintln!("steps of 5e-5: max |delta e| = {difference:e} over T = 1");
    // Measured 1.4e-8: the bound sits a factor 7 above it.
    assert!(difference <= 1e-7, "max |delta e| = {difference:e}");
}

/// Coarse steps of 10 periods: each takes 10 samples with the measurement held over the step. That is a
/// different loop: the law's implicit top-order term predicts one period ahead and sees no motion for
/// nine samples; every call succeeds, and the loop diverges (measured and reported, not hidden).
#[test]
fn steps_of_ten_periods_take_ten_samples() {
    let coarse = run(Backend::Fmi, &["fosmc_stc", "disturbance"], |o| {
        o.stop = Some(1.0);
        o.clock = Clock::Steps(vec![1e-3]);
    });
    let t = column(&coarse, "time");
    eprintln!("coarse steps of 1e-3: diverged at {:?} after {} points", coarse.diverged_at, t.len());
    let rows_before = t.len() - 1;
    let u = column(&coarse, "u_x");
    assert!(u[..rows_before].iter().all(|x| x.is_finite()));
    assert!(coarse.diverged_at.is_some_and(|at| at < 0.05), "{:?}", coarse.diverged_at);
}

/// A trace of some columns holds the very numbers of those columns of the whole trace, in the order
/// asked, and the run still stops where a column it does not record diverges (the coarse run above).
#[test]
fn a_trace_of_some_columns_is_those_of_the_whole_and_stops_where_any_diverges() {
    let coarse = |o: &mut Options| {
        o.stop = Some(1.0);
        o.clock = Clock::Steps(vec![1e-3]);
    };
    let whole = run(Backend::Fmi, &["fosmc_stc", "disturbance"], coarse);
    let some = run(Backend::Fmi, &["fosmc_stc", "disturbance"], |o| {
        coarse(o);
        o.columns = Some(vec!["x_d".into(), "time".into()]);
    });
    assert_eq!(some.columns, ["x_d", "time"]);
    assert!(whole.diverged_at.is_some() && some.diverged_at == whole.diverged_at, "{:?}", some.diverged_at);
    assert_eq!(some.len(), whole.len());
    for name in ["x_d", "time"] {
        let bits = |t: &Trace| column(t, name).iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&some), bits(&whole), "{name}");
    }
    assert!(column(&some, "x_d").iter().all(|x| x.abs() <= 1.0), "the recorded columns stay bounded");
}

/// Columns the system does not have, a column twice or none at all are refused before the run.
#[test]
fn a_trace_of_unknown_repeated_or_no_columns_is_refused() {
    for (asked, said) in [
        (vec!["time", "e_z"], "the system has no column 'e_z'; its columns are time, x, y,"),
        (vec!["u_x", "u_x"], "column 'u_x' is asked for twice"),
        (vec![], "no column asked for the trace"),
    ] {
        let mut options = Options::new(Backend::Fmi);
        options.columns = Some(asked.iter().map(|c| c.to_string()).collect());
        let refused = Simulation::new(&mut open(), &options).err().expect("refused");
        assert!(refused.starts_with(said), "{refused}");
    }
}

/// A variable-step master: steps drawn in [0.3, 3] sample periods.
#[test]
fn random_steps_between_a_third_and_three_periods_complete() {
    let mut seed = 0x9E3779B97F4A7C15u64;
    let steps: Vec<f64> = (0..997)
        .map(|_| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            1e-4 * (0.3 + 2.7 * (seed >> 11) as f64 / (1u64 << 53) as f64)
        })
        .collect();
    let random = run(Backend::Fmi, &["fosmc_stc", "disturbance"], |o| {
        o.stop = Some(1.0);
        o.clock = Clock::Steps(steps);
    });
    assert!(random.diverged_at.is_none());
    assert_eq!(*column(&random, "time").last().unwrap(), 1.0);
    let difference = max_error_difference(&random, &grid_run(1.0));
    eprintln!("random steps in [0.3, 3] periods: max |delta e| = {difference:e} over T = 1");
    // Measured 2.5e-3 (the measurement held over steps of up to three samples): the bound sits a factor
    // 4 above it, while a law that lost its grid moves e by order 1.
    assert!(difference < 1e-2, "{difference:e}");
}
