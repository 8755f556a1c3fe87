//! Unit tests of the CSV reader and writer.
use std::path::Path;

use super::*;
use crate::error::CsvProblem;

fn csv_error(text: &str) -> (usize, CsvProblem) {
    match parse_csv(text) {
        Err(DataError::Csv {
            path: None,
            line,
            problem,
        }) => (line, problem),
        other => panic!("expected a CSV error, got {other:?}"),
    }
}

#[test]
fn reads_groups_comments_and_optional_velocities() {
    let text = "# my demos\n\ndemo,t,x1,x2\r\na,0,0,0\na,1,1,2\n# between\nb, 0 ,5,5\nb,2,5,9\n";
    let demos = parse_csv(text).unwrap();
    assert_eq!(demos.len(), 2);
    assert_eq!(demos[0].id, "a");
    assert_eq!(demos[0].demonstration.velocities(), &[1.0, 2.0, 0.0, 0.0]);
    assert_eq!(demos[1].id, "b");
    assert_eq!(demos[1].demonstration.velocities(), &[0.0, 2.0, 0.0, 0.0]);
}

#[test]
fn write_then_parse_is_exact() {
    let a = Demonstration::new(
        vec![0.0, 0.1, 0.30000000000000004],
        vec![1e-300, -0.0, 1.0 / 3.0, 2.5e17, 0.0, -7.0],
        vec![0.1, 0.2, 0.3, 0.4, 0.0, 0.0],
        2,
    )
    .unwrap();
    let b = Demonstration::from_positions(vec![5.0, 6.0], vec![1.0, 2.0, 3.0, 5.0], 2).unwrap();
    let mut out = Vec::new();
    write_csv(&[a.clone(), b.clone()], &mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    assert!(text.starts_with("demo,t,x1,x2,v1,v2\n"));
    let back = parse_csv(&text).unwrap();
    let ids: Vec<&str> = back.iter().map(|d| d.id.as_str()).collect();
    assert_eq!(ids, ["0", "1"]);
    assert_eq!(back[0].demonstration, a);
    assert_eq!(back[1].demonstration, b);
}

#[test]
fn write_rejects_empty_and_mixed_dimensions() {
    assert!(matches!(
        write_csv(&[], Vec::new()),
        Err(DataError::NoDemonstrations)
    ));
    let one = Demonstration::from_positions(vec![0.0, 1.0], vec![0.0, 1.0], 1).unwrap();
    let two = Demonstration::from_positions(vec![0.0, 1.0], vec![0.0; 4], 2).unwrap();
    assert!(matches!(
        write_csv(&[one, two], Vec::new()),
        Err(DataError::MixedDimensions {
            index: 1,
            expected: 1,
            found: 2
        })
    ));
}

#[test]
fn header_errors() {
    assert!(matches!(csv_error(""), (1, CsvProblem::MissingHeader)));
    assert!(matches!(
        csv_error("# only\n\n"),
        (2, CsvProblem::MissingHeader)
    ));
    assert!(matches!(
        csv_error("id,t,x1\n"),
        (1, CsvProblem::BadHeaderColumn { column: 0, .. })
    ));
    assert!(matches!(
        csv_error("demo\n"),
        (1, CsvProblem::BadHeaderColumn { column: 1, .. })
    ));
    assert!(matches!(
        csv_error("demo,t\n"),
        (1, CsvProblem::NoPositionColumns)
    ));
    assert!(matches!(
        csv_error("#\ndemo,t,y1\n"),
        (2, CsvProblem::BadHeaderColumn { column: 2, .. })
    ));
    let (line, problem) = csv_error("demo,t,x1,x2,v1,w2\n");
    assert_eq!(line, 1);
    match problem {
        CsvProblem::BadHeaderColumn {
            column,
            expected,
            found,
        } => assert_eq!((column, expected.as_str(), found.as_str()), (5, "v2", "w2")),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        csv_error("demo,t,x1,x2,v1\n"),
        (1, CsvProblem::BadHeaderColumn { column: 5, .. })
    ));
    assert!(matches!(
        csv_error("demo,t,x1,v1,extra\n"),
        (1, CsvProblem::BadHeaderColumn { column: 4, .. })
    ));
    assert!(matches!(
        csv_error("demo,t,x1\n# none\n"),
        (1, CsvProblem::NoData)
    ));
}

#[test]
fn row_errors_name_their_line() {
    assert!(matches!(
        csv_error("demo,t,x1\na,0,1\na,1\n"),
        (
            3,
            CsvProblem::WrongFieldCount {
                expected: 3,
                found: 2
            }
        )
    ));
    assert!(matches!(
        csv_error("demo,t,x1\na,0,1\na,1,1,1\n"),
        (
            3,
            CsvProblem::WrongFieldCount {
                expected: 3,
                found: 4
            }
        )
    ));
    assert!(matches!(
        csv_error("demo,t,x1\n,0,1\n"),
        (2, CsvProblem::EmptyDemoId)
    ));
    let (line, problem) = csv_error("demo,t,x1\na,0,1\na,1,one\n");
    assert_eq!(line, 3);
    assert!(matches!(problem, CsvProblem::BadNumber { column: 2, ref text } if text == "one"));
    assert!(matches!(
        csv_error("demo,t,x1\na,0,1\na,1,1\nb,0,1\nb,1,1\na,2,2\n"),
        (6, CsvProblem::DemoReappears { first_line: 2, .. })
    ));
}

#[test]
fn invalid_demonstrations_point_at_the_sample() {
    let (line, problem) = csv_error("demo,t,x1\na,0,1\na,1,1\nb,0,1\nb,1,2\nb,1,3\n");
    assert_eq!(line, 6);
    match problem {
        CsvProblem::InvalidDemonstration { demo, source } => {
            assert_eq!(demo, "b");
            assert!(matches!(
                *source,
                DataError::TimeNotIncreasing { sample: 2 }
            ));
        }
        other => panic!("{other:?}"),
    }
    let (line, problem) = csv_error("demo,t,x1,v1\na,0,1,0\na,1,1,NaN\n");
    assert_eq!(line, 3);
    assert!(matches!(
        problem,
        CsvProblem::InvalidDemonstration { source, .. }
            if matches!(*source, DataError::NonFiniteValue { sample: 1, .. })
    ));
    let (line, problem) = csv_error("demo,t,x1\na,0,1\na,1,1\nb,0,inf\n");
    assert_eq!(line, 4);
    assert!(matches!(problem, CsvProblem::InvalidDemonstration { .. }));
    let (line, problem) = csv_error("demo,t,x1\na,0,1\na,1,1\nb,0,1\n");
    assert_eq!(line, 4);
    assert!(matches!(
        problem,
        CsvProblem::InvalidDemonstration { source, .. }
            if matches!(*source, DataError::TooFewSamples { len: 1 })
    ));
}

#[test]
fn read_csv_names_the_file() {
    let missing = Path::new("/nonexistent/cgmr-data/demos.csv");
    match read_csv(missing) {
        Err(DataError::Io { path: Some(p), .. }) => assert_eq!(p, missing),
        other => panic!("{other:?}"),
    }
    let file = std::env::temp_dir().join(format!("cgmr-data-csv-{}.csv", std::process::id()));
    std::fs::write(&file, "demo,t,x1\na,0,1\na,0,2\n").unwrap();
    let result = read_csv(&file);
    std::fs::remove_file(&file).unwrap();
    match result {
        Err(DataError::Csv {
            path: Some(p),
            line: 3,
            ..
        }) => assert_eq!(p, file),
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_number_cap_stops_at_the_first_row_beyond_it() {
    // 1 + 2 * 2 = 5 numbers per sample: 3 samples fit in 15, the 4th (line 6) does not.
    let text = b"demo,t,x1,x2\na,0,0,0\n# note\na,1,1,1\na,2,2,2\na,3,3,3\n";
    assert_eq!(
        parse::parse_limited(&text[..text.len() - 8], None, 15).unwrap()[0]
            .demonstration
            .len(),
        3
    );
    match parse::parse_limited(text, None, 15) {
        Err(DataError::Csv {
            line: 6,
            problem: CsvProblem::TooManyValues { limit: 15 },
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn too_many_position_columns_are_refused_and_the_widest_header_is_read() {
    let header = |dim: usize| {
        let mut h = String::from("demo,t");
        for c in 1..=dim {
            h.push_str(&format!(",x{c}"));
        }
        for c in 1..=dim {
            h.push_str(&format!(",v{c}"));
        }
        h
    };
    let zeros = |n: usize| vec!["0"; n].join(",");
    let widest = format!(
        "{}\na,0,{}\na,1,{}\n",
        header(MAX_DIM),
        zeros(2 * MAX_DIM),
        zeros(2 * MAX_DIM)
    );
    assert_eq!(parse_csv(&widest).unwrap()[0].demonstration.dim(), MAX_DIM);
    assert!(matches!(
        csv_error(&header(MAX_DIM + 1)),
        (1, CsvProblem::TooManyDimensions { limit: MAX_DIM })
    ));
    // A header of a million columns is refused without a list as long as the line.
    let long = format!("demo,t,x1,{}", vec!["v1"; 1_000_000].join(","));
    assert!(matches!(
        csv_error(&long),
        (1, CsvProblem::BadHeaderColumn { column: 4, .. })
    ));
}

#[test]
fn messages_show_at_most_an_excerpt_of_the_input() {
    let long_id = "d".repeat(10_000);
    let text = format!("demo,t,x1\n{long_id},0,1\n{long_id},1,1\nb,0,1\nb,1,1\n{long_id},2,1\n");
    let message = parse_csv(&text).unwrap_err().to_string();
    assert!(message.len() < 200, "{message}");
    assert!(
        message.contains("ddd...") && message.contains("line 6"),
        "{message}"
    );
}
