//! Only creation allocates: a whole survey of `blucy_autopilot_update` calls (with telemetry reads, a
//! path replacement within the capacity and a reset) makes no heap allocation. A counting global
//! allocator (`stats_alloc`) counts every `alloc` and `realloc` of the process, so this test binary has no
//! test harness (`harness = false` in `Cargo.toml`): `main` runs on the only thread, and nothing else can
//! allocate while the region is counted (libtest's own threads did, and made a `#[test]` version of this
//! check fail about once in fifty runs).

mod common;

use std::alloc::System;
use std::ffi::CString;
use std::ptr;

use blucy::{
    blucy_autopilot_destroy, blucy_autopilot_new_from_toml, blucy_autopilot_reset, blucy_autopilot_set_path,
    blucy_autopilot_telemetry, blucy_autopilot_update, BlucyStatus, BlucyTelemetry, BlucyUpdateStatus,
    BLUCY_UPDATE_FINISHED,
};
use blucy_core::config::PAPER_SURVEY;
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// A kinematic stand-in for the vehicle (no plant: only the autopilot's allocations are counted):
/// moves at the commanded surge reference along the desired heading.
fn advance(eta: &mut [f64; 6], nu: &mut [f64; 6], tel: &BlucyTelemetry, dt: f64) {
    let (u, w) = (tel.guidance.x_r[0], tel.guidance.x_r[1]);
    let psi = tel.guidance.psi_d;
    eta[0] += u * psi.cos() * dt;
    eta[1] += u * psi.sin() * dt;
    eta[2] += w * dt;
    eta[5] = psi;
    *nu = [u, 0.0, w, 0.0, 0.0, tel.guidance.x_r[2]];
}

fn main() {
    updates_telemetry_path_replacement_and_reset_allocate_nothing();
    println!("ok   updates, telemetry, path replacement and reset allocate nothing");
}

fn updates_telemetry_path_replacement_and_reset_allocate_nothing() {
    let config = CString::new(common::CASE2).unwrap();
    let wp = common::survey();
    let mut ap = ptr::null_mut();
    // SAFETY: NUL-terminated config, 45 doubles of waypoints, writable `ap`.
    let status = unsafe {
        blucy_autopilot_new_from_toml(
            config.as_ptr(),
            ptr::null(),
            wp.as_ptr(),
            PAPER_SURVEY.len(),
            32,
            &mut ap,
            ptr::null_mut(),
            0,
        )
    };
    assert_eq!(status, BlucyStatus::Ok);
    let reversed: Vec<f64> = PAPER_SURVEY.iter().rev().flatten().copied().collect();
    let mut err = [0 as std::ffi::c_char; 128];

    let region = Region::new(GLOBAL);
    let mut eta = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let mut nu = [0.0; 6];
    let mut rpm = [0.0; 6];
    let mut tel = BlucyTelemetry::default();
    let mut finished = 0;
    let mut ticks = 0;
    for leg in 0..2 {
        for k in 0..40_000 {
            let mut st = BlucyUpdateStatus::default();
            // SAFETY: live handle; local buffers of the lengths passed.
            let code = unsafe {
                blucy_autopilot_update(
                    ap,
                    f64::from(k) * 0.05,
                    eta.as_ptr(),
                    6,
                    nu.as_ptr(),
                    6,
                    rpm.as_mut_ptr(),
                    6,
                    &mut st,
                )
            };
            assert_eq!(code, BlucyStatus::Ok);
            // SAFETY: live handle, `tel` a local of the size passed.
            let code = unsafe { blucy_autopilot_telemetry(ap, &mut tel, size_of::<BlucyTelemetry>()) };
            assert_eq!(code, BlucyStatus::Ok);
            ticks += 1;
            if st.flags & BLUCY_UPDATE_FINISHED != 0 {
                finished += 1;
                break;
            }
            advance(&mut eta, &mut nu, &tel, 0.05);
        }
        if leg == 0 {
            // Fly the survey back: a new path within the capacity, then a reset of the controller too.
            // SAFETY: live handle, 45 doubles, `err` writable for its length.
            let code = unsafe {
                blucy_autopilot_set_path(ap, reversed.as_ptr(), PAPER_SURVEY.len(), err.as_mut_ptr(), err.len())
            };
            assert_eq!(code, BlucyStatus::Ok);
            // SAFETY: live handle.
            assert_eq!(unsafe { blucy_autopilot_reset(ap) }, BlucyStatus::Ok);
        }
    }
    let change = region.change();
    assert_eq!(finished, 2, "both legs must reach their end ({ticks} ticks)");
    assert!(rpm.iter().all(|r| r.is_finite()));
    assert_eq!(change.allocations + change.reallocations, 0, "{ticks} ticks allocated: {change:?}");
    // SAFETY: live handle, destroyed once.
    assert_eq!(unsafe { blucy_autopilot_destroy(ap) }, BlucyStatus::Ok);
}
