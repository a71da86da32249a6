//! Draws: `--draw K` registers with other farthest-point samples of the clouds and other RANSAC
//! seeds. The same draw repeats bit for bit; another registers the shipped example as well from
//! other samples, and says which draw it was. Where the first draw is unsure (`--redraw-gate`),
//! the next one is tried and the more confident kept.

mod common;

use common::*;
use imlove::geometry::se3::isotropic_errors;
use imlove::io::matrix::read_rigid;

fn register_json(draw: &str, redraw_gate: &str) -> serde_json::Value {
    register_example_json(&["--draw", draw, "--redraw-gate", redraw_gate])
}

#[test]
fn another_draw_samples_anew_and_still_recovers_the_example_and_a_draw_repeats() {
    let gt = read_rigid(&example().join("gt.txt"), 1e-4).unwrap();
    let (first, again, other) = (register_json("0", "0"), register_json("0", "0"), register_json("2", "0"));
    assert_eq!(first["T"], again["T"], "the same draw gives the same T");
    assert_eq!(first["network_T"], again["network_T"]);
    assert_eq!((first["draw"].as_u64(), other["draw"].as_u64()), (Some(0), Some(2)));
    // Another draw's network saw other samples: its soft-SVD estimate differs...
    assert_ne!(first["network_T"], other["network_T"], "draw 2 sampled the clouds as draw 0 did");
    // ...and both draws register the pair.
    for json in [&first, &other] {
        let (rre, rte) = isotropic_errors(&rigid_of(&json["T"]), &gt);
        assert!(rre < 5.0 && rte < 0.3, "draw {}: RRE {rre} deg, RTE {rte} m", json["draw"]);
    }
}

#[test]
fn an_unsure_first_draw_is_drawn_again_and_the_more_confident_kept() {
    let gt = read_rigid(&example().join("gt.txt"), 1e-4).unwrap();
    // Always drawn again (gate 1): reported, with the next draw's confidence, and the kept
    // estimate is the more confident of the two.
    let json = register_json("0", "1");
    let redraw = &json["redraw"];
    assert_eq!(redraw["draw"].as_u64(), Some(1), "{redraw}");
    let (kept, next) = (json["confidence"].as_f64().unwrap(), redraw["confidence"].as_f64().unwrap());
    let first = register_json("0", "0");
    let first_conf = first["confidence"].as_f64().unwrap();
    if redraw["kept"].as_bool().unwrap() {
        assert!(next > first_conf && kept == next, "kept the next draw: {kept} {next} {first_conf}");
    } else {
        assert!(kept == first_conf && first_conf >= next, "kept the first: {kept} {next} {first_conf}");
        assert_eq!(json["T"], first["T"]);
    }
    let (rre, rte) = isotropic_errors(&rigid_of(&json["T"]), &gt);
    assert!(rre < 5.0 && rte < 0.3, "RRE {rre} deg, RTE {rte} m");
    // Never drawn again (gate 0), nor where sure: the example is registered beyond 0.5.
    assert!(first["redraw"].is_null());
    assert!(first_conf > 0.5 && register_json("0", "0.5")["redraw"].is_null());
}
