use super::*;
use std::fmt::Debug;

fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("granmix-io-tables-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes `rows`, reads them back and returns the text: the rows must come back equal with
/// `-0.0` read as `0.0` (which `==` does not tell apart, so the text is checked for it).
fn round_trip<R>(name: &str, rows: Vec<R>) -> String
where
    R: Serialize + DeserializeOwned + Default + PartialEq + Debug,
{
    let dir = folder(name);
    let path = dir.join(format!("{name}.csv"));
    write_table(&path, &rows).unwrap();
    let back: Vec<R> = read_table(&path).unwrap();
    assert_eq!(back, rows);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(!negative_zero(&text), "negative zero written: {text}");
    assert_eq!(text.lines().next().unwrap(), header::<R>());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "no temporary left");
    std::fs::remove_dir_all(&dir).unwrap();
    text
}

fn negative_zero(text: &str) -> bool {
    text.split([',', '\n']).any(|cell| cell.starts_with("-0") && cell.parse::<f64>() == Ok(0.0))
}

/// Numbers that `{:.6}` would have rounded: they must come back bit for bit.
const AWKWARD: [f64; 4] = [0.1 + 0.2, 1.0 / 3.0, 6.02214076e23, 1e-300];

#[test]
fn time_series_rows_round_trip() {
    let mut rows = vec![TimeSeriesRow { phase: "fill".into(), ..Default::default() }];
    rows[0].kinetic_energy = -0.0;
    rows[0].stirrer_torque = -0.0;
    for (k, x) in AWKWARD.iter().enumerate() {
        rows.push(TimeSeriesRow {
            time: *x,
            phase: "mix".into(),
            stirrer_rpm: 400.0,
            excipient_parcels: 1000 + k,
            api_parcels: 100,
            kinetic_energy: x * 2.0,
            rotational_energy: x / 7.0,
            stirrer_torque: -x,
            stirrer_power: *x,
            contacts: 4000,
            mixing_degree: Some(*x),
            mixing_degree_normalised: Some(0.0),
            lacey: None,
            rsd_cells: Some(-0.0),
            porosity: Some(0.4),
            discharged: 0.0,
        });
    }
    let text = round_trip("timeseries", rows);
    assert!(text.starts_with(
        "time_s,phase,stirrer_rpm,excipient_parcels,api_parcels,kinetic_energy_J,rotational_energy_J,\
         stirrer_torque_Nm,stirrer_power_W,contacts,mixing_degree,mixing_degree_normalised,lacey,rsd_cells,porosity,\
         discharged_kg\n0,fill,0,0,0,0,0,0,0,0,,,,,,0\n"
    ));
    assert!(text.contains(",0.30000000000000004,0,,0,0.4,0\n"), "{text}");
}

#[test]
fn discharge_rows_round_trip() {
    let rows = vec![
        DischargeRow { time: 0.2 + 1e-17, id: 7, species: 1, mass: 1.5e-9, radius: 6e-4 },
        DischargeRow { time: 1.0 / 3.0, id: 4_000_000_000, species: 0, mass: -0.0, radius: 0.1 + 0.2 },
    ];
    let text = round_trip("discharge", rows);
    assert!(text.starts_with("time_s,id,species,mass_kg,radius_m\n"), "{text}");
}

#[test]
fn mixing_rows_round_trip() {
    let rows = vec![
        MixingRow { time: -0.0, ..Default::default() },
        MixingRow {
            time: AWKWARD[0],
            mixing_degree: Some(AWKWARD[1]),
            mixing_degree_normalised: Some(-0.0),
            mixing_degree_weighted: None,
            random_expectation: Some(AWKWARD[3]),
            cells: Some(120),
            lacey_number: Some(0.97),
            lacey_mass: None,
            rsd_cells: Some(0.05),
            rsd_cells_random: Some(0.01),
            porosity: Some(0.42),
            bulk_density: Some(812.5),
        },
    ];
    let text = round_trip("mixing", rows);
    assert!(text.contains("\n0,,,,,,,,,,,\n"), "{text}");
}

#[test]
fn cell_size_rows_round_trip() {
    let rows = vec![
        CellSizeRow {
            cell_x: 10.0,
            cell_y: 10.0,
            cell_z: 10.0 / 3.0,
            mean_population: 12.25,
            cells: 40,
            ..Default::default()
        },
        CellSizeRow {
            cell_x: 7.5,
            cell_y: -0.0,
            cell_z: 1e-3,
            mean_population: 0.0,
            cells: 0,
            mixing_degree: Some(0.8),
            mixing_degree_normalised: Some(AWKWARD[1]),
            chosen: true,
        },
    ];
    let text = round_trip("cell_size_study", rows);
    assert!(text.contains(",true\n"), "{text}");
}

#[test]
fn sampling_rows_round_trip_and_write_no_negative_zero() {
    let rows = vec![
        SamplingRow { sample: 1, time: 0.35, mass: 1e-3, parcels: 12, api_mass_fraction: -0.0 },
        SamplingRow { sample: 2, time: AWKWARD[0], mass: AWKWARD[1], parcels: 0, api_mass_fraction: 0.0 },
    ];
    let text = round_trip("sampling", rows);
    assert_eq!(
        text,
        "sample,time_s,mass_kg,parcels,api_mass_fraction\n1,0.35,0.001,12,0\n2,0.30000000000000004,0.3333333333333333,0,0\n"
    );
}

#[test]
fn dataset_rows_round_trip() {
    round_trip(
        "samples",
        vec![SampleRow { sample: 1, api_mass_fraction: 0.1 }, SampleRow { sample: 2, api_mass_fraction: -0.0 }],
    );
    let text = round_trip(
        "series",
        vec![SeriesRow { time: 0.0, value: -0.0, sigma: None }, SeriesRow { time: 0.1, value: 1.5, sigma: Some(0.02) }],
    );
    assert_eq!(text, "time_s,value,sigma\n0,0,\n0.1,1.5,0.02\n");
}

#[test]
fn study_results_round_trip_with_their_settings() {
    let dir = folder("results");
    let path = dir.join("results.csv");
    let point = |k: usize, status: &str| StudyPointColumns {
        index: k,
        key: format!("k{k}"),
        blocks: "speed; fill".into(),
        replicate: 1,
        seed: 42 + k as u64,
        status: status.into(),
    };
    let done = StudyResultColumns {
        mixing_degree: Some(AWKWARD[1]),
        t90: Some(-0.0),
        parcels: 5000,
        cached: true,
        warnings: "torque high, \"jammed\"".into(),
        ..Default::default()
    };
    let failed = StudyResultColumns { error: "the run went unstable".into(), ..Default::default() };
    let settings = vec!["speed".to_string(), "fill".to_string()];
    let rows = vec![
        (point(0, "done"), vec!["400 rpm".to_string(), "0.5, layered".to_string()], done),
        (point(1, "failed"), vec!["100 rpm".to_string(), String::new()], failed),
    ];
    write_table_with_columns(&path, &settings, &rows).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("index,key,blocks,replicate,seed,status,speed,fill,mixing_degree,"), "{text}");
    assert!(text.lines().next().unwrap().ends_with(",particle_steps_per_s,parcels,cached,error,warnings"));
    assert!(!negative_zero(&text), "{text}");
    let mut r = csv::Reader::from_path(&path).unwrap();
    let records: Vec<csv::StringRecord> = r.records().map(|r| r.unwrap()).collect();
    assert_eq!(&records[0][7], "0.5, layered");
    assert_eq!(&records[0][records[0].len() - 1], "torque high, \"jammed\"");
    let bad = vec![(point(0, "done"), vec!["400 rpm".to_string()], StudyResultColumns::default())];
    let e = write_table_with_columns(&path, &settings, &bad).unwrap_err();
    assert_eq!(e.line, Some(2), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn read_errors_name_the_file_and_the_line() {
    let dir = folder("errors");
    let path = dir.join("discharge.csv");
    std::fs::write(&path, "time_s,id,species,mass_kg,radius_m\n0.1,1,0,1e-9,1e-3\n# a comment\n0.2,2,zero,1e-9,1e-3\n")
        .unwrap();
    let e = read_table::<DischargeRow>(&path).unwrap_err();
    assert_eq!(e.line, Some(4), "{e}");
    let text = e.to_string();
    assert!(text.contains("discharge.csv: line 4: column 3"), "{text}");
    // A column missing from the header.
    std::fs::write(&path, "time_s,id,mass_kg,radius_m\n0.1,1,1e-9,1e-3\n").unwrap();
    let e = read_table::<DischargeRow>(&path).unwrap_err().to_string();
    assert!(e.contains("discharge.csv: line 2") && e.contains("species"), "{e}");
    // A row of the wrong length.
    std::fs::write(&path, "time_s,id,species,mass_kg,radius_m\n0.1,1,0,1e-9\n").unwrap();
    let e = read_table::<DischargeRow>(&path).unwrap_err().to_string();
    assert!(e.contains("discharge.csv: line 2: 4 cells where the header has 5"), "{e}");
    let lines = read_table_lines::<DischargeRow>(&dir.join("none.csv")).unwrap_err().to_string();
    assert!(lines.contains("none.csv"), "{lines}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn appended_rows_share_one_header_and_are_cut_back_on_resume() {
    let dir = folder("append");
    let path = dir.join("discharge.csv");
    let row = |k: u32| DischargeRow { time: k as f64 * 0.1, id: k, species: (k % 2) as u16, mass: 1e-9, radius: 1e-3 };
    append_rows::<DischargeRow>(&path, &[]).unwrap();
    assert!(!path.exists(), "nothing to append, no file");
    append_rows(&path, &[row(1), row(2)]).unwrap();
    append_rows(&path, &[row(3)]).unwrap();
    assert_eq!(read_table::<DischargeRow>(&path).unwrap(), [row(1), row(2), row(3)]);
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(text.matches("time_s").count(), 1, "{text}");
    // A row cut short by a kill, then the checkpoint's two rows kept.
    std::fs::write(&path, format!("{text}0.4,4,0,1e-")).unwrap();
    keep_rows(&path, 2).unwrap();
    assert_eq!(read_table::<DischargeRow>(&path).unwrap(), [row(1), row(2)]);
    keep_rows(&path, 5).unwrap();
    assert_eq!(read_table::<DischargeRow>(&path).unwrap(), [row(1), row(2)]);
    std::fs::write(&path, format!("{}\n0.4,4,0,1e-", header::<DischargeRow>())).unwrap();
    keep_rows(&path, 1).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), format!("{}\n", header::<DischargeRow>()));
    std::fs::write(&path, "").unwrap();
    keep_rows(&path, 0).unwrap();
    append_rows(&path, &[row(5)]).unwrap();
    assert_eq!(read_table::<DischargeRow>(&path).unwrap(), [row(5)]);
    // An empty table is its header.
    write_table::<TimeSeriesRow>(&path, &[]).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), format!("{}\n", header::<TimeSeriesRow>()));
    assert!(read_table::<TimeSeriesRow>(&path).unwrap().is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn tables_of_the_fixed_precision_format_still_read() {
    let dir = folder("old");
    let path = dir.join("sampling.csv");
    std::fs::write(&path, "sample,time_s,mass_kg,parcels,api_mass_fraction\n1,3.500000e-1,1.000000e-3,12,-0.000000\n")
        .unwrap();
    let rows = read_table::<SamplingRow>(&path).unwrap();
    assert_eq!(rows, [SamplingRow { sample: 1, time: 0.35, mass: 1e-3, parcels: 12, api_mass_fraction: 0.0 }]);
    std::fs::remove_dir_all(&dir).unwrap();
}
