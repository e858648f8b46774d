use super::*;

/// A JSON value, parsed by the tiny parser below.
#[derive(Debug, Clone, PartialEq)]
enum Json {
    Null,
    Num(f64),
    Str(String),
    Arr(Vec<Json>),
    Obj(Vec<(String, Json)>),
}

impl Json {
    fn get(&self, key: &str) -> &Json {
        match self {
            Json::Obj(kv) => {
                &kv.iter()
                    .find(|(k, _)| k == key)
                    .unwrap_or_else(|| panic!("no {key}"))
                    .1
            }
            _ => panic!("not an object: {self:?}"),
        }
    }
    fn arr(&self) -> &[Json] {
        match self {
            Json::Arr(a) => a,
            _ => panic!("not an array: {self:?}"),
        }
    }
    fn num(&self) -> f64 {
        match self {
            Json::Num(v) => *v,
            _ => panic!("not a number: {self:?}"),
        }
    }
    fn str(&self) -> &str {
        match self {
            Json::Str(s) => s,
            _ => panic!("not a string: {self:?}"),
        }
    }
}

/// Parses the JSON subset GeoJSON here needs (no escapes, no booleans);
/// panics on anything malformed. Returns the value and the rest.
fn parse(s: &str) -> (Json, &str) {
    let s = s.trim_start();
    let (c, rest) = s.split_at(1);
    match c {
        "{" => {
            let mut kv = Vec::new();
            let mut rest = rest.trim_start();
            if let Some(r) = rest.strip_prefix('}') {
                return (Json::Obj(kv), r);
            }
            loop {
                let (key, r) = parse(rest);
                let r = r.trim_start().strip_prefix(':').expect("colon");
                let (value, r) = parse(r);
                kv.push((key.str().to_string(), value));
                let r = r.trim_start();
                if let Some(r) = r.strip_prefix(',') {
                    rest = r;
                } else {
                    return (Json::Obj(kv), r.strip_prefix('}').expect("close brace"));
                }
            }
        }
        "[" => {
            let mut items = Vec::new();
            let mut rest = rest.trim_start();
            if let Some(r) = rest.strip_prefix(']') {
                return (Json::Arr(items), r);
            }
            loop {
                let (value, r) = parse(rest);
                items.push(value);
                let r = r.trim_start();
                if let Some(r) = r.strip_prefix(',') {
                    rest = r;
                } else {
                    return (
                        Json::Arr(items),
                        r.strip_prefix(']').expect("close bracket"),
                    );
                }
            }
        }
        "\"" => {
            let end = rest.find('"').expect("closing quote");
            (Json::Str(rest[..end].to_string()), &rest[end + 1..])
        }
        _ if s.starts_with("null") => (Json::Null, &s[4..]),
        _ => {
            let end = s
                .find(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c)))
                .unwrap_or(s.len());
            let text = &s[..end];
            // JSON's number grammar: no leading '+', no bare '.5' or '5.'.
            assert!(
                !text.starts_with('+') && !text.starts_with('.') && !text.ends_with('.'),
                "{text}"
            );
            (
                Json::Num(text.parse().unwrap_or_else(|_| panic!("bad number {text}"))),
                &s[end..],
            )
        }
    }
}

fn parse_all(s: &str) -> Json {
    let (v, rest) = parse(s);
    assert!(rest.trim().is_empty(), "trailing {rest}");
    v
}

#[test]
fn one_feature_per_level_with_the_right_geometry() {
    let levels = vec![
        (-100.0, vec![vec![[0.0, 1.0], [2.5, 3.0]]]),
        (
            -200.0,
            vec![
                vec![[0.0, 0.0], [1.0, 0.0]],
                vec![[5.0, 5.0], [6.0, 6.0], [7.0, 5.0]],
            ],
        ),
        (-300.0, vec![]),
    ];
    let doc = parse_all(&chart_geojson(&levels));
    assert_eq!(doc.get("type").str(), "FeatureCollection");
    let features = doc.get("features").arr();
    assert_eq!(features.len(), 3);
    for (f, (level, _)) in features.iter().zip(&levels) {
        assert_eq!(f.get("type").str(), "Feature");
        assert_eq!(f.get("properties").get("level").num(), *level);
    }
    let g0 = features[0].get("geometry");
    assert_eq!(g0.get("type").str(), "LineString");
    assert_eq!(g0.get("coordinates").arr()[1].arr()[0].num(), 2.5);
    let g1 = features[1].get("geometry");
    assert_eq!(g1.get("type").str(), "MultiLineString");
    assert_eq!(g1.get("coordinates").arr().len(), 2);
    assert_eq!(g1.get("coordinates").arr()[1].arr().len(), 3);
    let g2 = features[2].get("geometry");
    assert_eq!(g2.get("type").str(), "MultiLineString");
    assert!(g2.get("coordinates").arr().is_empty());
    assert_eq!(
        parse_all(&chart_geojson(&[])).get("features").arr().len(),
        0
    );
}

#[test]
fn coordinates_round_trip_bit_for_bit() {
    let mut x: u64 = 0x0123_4567_89ab_cdef;
    let mut line = Vec::new();
    for _ in 0..2000 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let v = f64::from_bits(x);
        if v.is_finite() {
            line.push([v, v * 1e-3]);
        }
    }
    line.extend([
        [0.1, -0.0],
        [1e-300, 5e-324],
        [1.7976931348623157e308, -123456.789],
    ]);
    let json = chart_geojson(&[(0.1 + 0.2, vec![line.clone()])]);
    let doc = parse_all(&json);
    let f = &doc.get("features").arr()[0];
    assert_eq!(
        f.get("properties").get("level").num().to_bits(),
        (0.1f64 + 0.2).to_bits()
    );
    let coords = f.get("geometry").get("coordinates").arr();
    let finite: Vec<[f64; 2]> = line.into_iter().filter(|p| p[1].is_finite()).collect();
    assert_eq!(coords.len(), finite.len());
    for (c, p) in coords.iter().zip(&finite) {
        assert_eq!(c.arr()[0].num().to_bits(), p[0].to_bits());
        assert_eq!(c.arr()[1].num().to_bits(), p[1].to_bits());
    }
}

#[test]
fn what_geojson_cannot_hold_is_dropped() {
    let levels = vec![(
        f64::NAN,
        vec![
            vec![[0.0, 0.0], [f64::INFINITY, 1.0], [1.0, 1.0]],
            vec![[3.0, 3.0]],
            vec![[f64::NAN, 0.0], [1.0, 2.0]],
        ],
    )];
    let json = chart_geojson(&levels);
    assert!(!json.contains("NaN") && !json.contains("inf"), "{json}");
    let doc = parse_all(&json);
    let f = &doc.get("features").arr()[0];
    assert_eq!(f.get("properties").get("level"), &Json::Null);
    let g = f.get("geometry");
    assert_eq!(g.get("type").str(), "LineString", "only one line survives");
    assert_eq!(g.get("coordinates").arr().len(), 2);
}
