//! Every error has a clear message and its exit code: 2 for a wrong command line, 1 for
//! a command that could not be carried out.

mod common;

use common::{Scratch, cgmr, learn, write_demos};

/// A small learned 2-D model in `scratch`; returns (demos, model) paths.
fn learned(scratch: &Scratch) -> (std::path::PathBuf, std::path::PathBuf) {
    let (demos, model) = (scratch.path("demos.csv"), scratch.path("model.cgmr"));
    write_demos(&demos, &[3.0, 4.0], 10.0, 60, 0.05);
    learn(&demos, &model, &["--components", "1..3"]).ok();
    (demos, model)
}

#[test]
fn a_file_that_is_not_a_model() {
    let scratch = Scratch::new("not-a-model");
    let (demos, _) = learned(&scratch);
    for command in ["inspect", "eval"] {
        let mut args = vec![command.as_ref(), demos.as_os_str()];
        if command == "eval" {
            args.push(demos.as_os_str());
        }
        cgmr(&args).fails(1, "not a cgmr model");
    }
    cgmr(&["inspect".as_ref(), scratch.path("missing.cgmr").as_os_str()])
        .fails(1, "cannot read model");
    // A truncated model.
    let bytes = std::fs::read(scratch.path("model.cgmr")).unwrap();
    let cut = scratch.path("cut.cgmr");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    cgmr(&["inspect".as_ref(), cut.as_os_str()]).fails(1, "cannot read model");
}

#[test]
fn csv_errors_name_their_line() {
    let scratch = Scratch::new("csv-errors");
    let bad = scratch.path("bad.csv");
    std::fs::write(&bad, "demo,t,x1,x2\na,0,1,2\na,0.1,1,oops\n").unwrap();
    let model = scratch.path("model.cgmr");
    let run = learn(&bad, &model, &[]);
    run.fails(1, "line 3: field 4 `oops` is not a number");
    assert!(!model.exists());
    std::fs::write(&bad, "demo,t,x1\na,0,1\na,0,2\n").unwrap();
    learn(&bad, &model, &[]).fails(1, "line 3");
    learn(&scratch.path("missing.csv"), &model, &[]).fails(1, "cannot read demonstrations");
}

#[test]
fn points_of_the_wrong_dimension_or_not_numbers() {
    let scratch = Scratch::new("bad-points");
    let (demos, model) = learned(&scratch);
    let rollout = |start: &str| {
        cgmr(&[
            "rollout".as_ref(),
            model.as_os_str(),
            "--start".as_ref(),
            start.as_ref(),
        ])
    };
    rollout("1,2,3").fails(
        2,
        "--start has 3 coordinates, but the model is 2-dimensional",
    );
    rollout("1").fails(2, "--start has 1 coordinates");
    rollout("1,x").fails(2, "`x` is not a number");
    rollout("1,NaN").fails(2, "not a finite number");
    // Negative coordinates need no `=`.
    rollout("-1,-2").ok();
    cgmr(&[
        "rollout".as_ref(),
        model.as_os_str(),
        "--start".as_ref(),
        "1,2".as_ref(),
        "--target".as_ref(),
        "0,0,0".as_ref(),
    ])
    .fails(2, "--target has 3 coordinates");
    learn(&demos, &scratch.path("other.cgmr"), &["--target", "1"]).fails(
        2,
        "--target has 1 coordinates, but the demonstrations are 2-dimensional",
    );
    // Demonstrations of another dimension than the model's.
    let spatial = scratch.path("spatial.csv");
    write_demos(&spatial, &[1.0, 2.0, 3.0], 10.0, 30, 0.05);
    cgmr(&["eval".as_ref(), model.as_os_str(), spatial.as_os_str()])
        .fails(2, "is 3-dimensional, but the model is 2-dimensional");
}

#[test]
fn bad_settings_are_usage_errors() {
    let scratch = Scratch::new("bad-settings");
    let (demos, model) = learned(&scratch);
    let out = scratch.path("m.cgmr");
    let learn_with = |options: &[&str]| learn(&demos, &out, options);
    learn_with(&["--components", "0..3"]).fails(2, "not a range of component counts");
    learn_with(&["--components", "5..2"]).fails(2, "not a range of component counts");
    learn_with(&["--rate", "-1"]).fails(2, "rate");
    learn_with(&["--subsample", "0"]).fails(2, "subsample");
    learn_with(&["--measure", "l7"]).fails(2, "invalid value 'l7'");
    cgmr(&[
        "rollout".as_ref(),
        model.as_os_str(),
        "--start".as_ref(),
        "1,2".as_ref(),
        "--dt".as_ref(),
        "0".as_ref(),
    ])
    .fails(2, "dt");
    cgmr(&[
        "eval".as_ref(),
        model.as_os_str(),
        demos.as_os_str(),
        "--grid".as_ref(),
        "1000".as_ref(),
    ])
    .fails(2, "more than 100000 starts");
    cgmr(&["frobnicate"]).fails(2, "unrecognized subcommand");
    cgmr(&["learn"]).fails(2, "required");
    // Help is not an error.
    assert!(cgmr(&["--help"]).ok().contains("learn"));
}

#[test]
fn unwritable_outputs() {
    let scratch = Scratch::new("unwritable");
    let (demos, model) = learned(&scratch);
    let nowhere = scratch.path("no/such/dir/out");
    learn(&demos, &nowhere, &[]).fails(1, "cannot write model");
    cgmr(&[
        "rollout".as_ref(),
        model.as_os_str(),
        "--start".as_ref(),
        "1,2".as_ref(),
        "-o".as_ref(),
        nowhere.as_os_str(),
    ])
    .fails(1, "cannot write");
    cgmr(&[
        "plot".as_ref(),
        model.as_os_str(),
        "--demos".as_ref(),
        demos.as_os_str(),
        "-o".as_ref(),
        nowhere.as_os_str(),
    ])
    .fails(1, "cannot write");
}
