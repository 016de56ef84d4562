use super::*;
use crate::flatten::Library;
use crate::flatten::flat::{EventSample, EventTerm};
use crate::syntax::ModelBlock;

/// The last definition of `src`, flattened, with its events lowered.
fn lowered(src: &str) -> syn::Result<FlatModel> {
    let block: ModelBlock = syn::parse_str(src).unwrap();
    let (lib, _) = Library::build(&block, "test", &[]).unwrap();
    lower_events(crate::flatten::flatten_entry(&lib, block.models.len() - 1)?)
}

fn equations(m: &FlatModel) -> Vec<String> {
    m.equations
        .iter()
        .map(|e| format!("{} = {}", m.print(&e.lhs), m.print(&e.rhs)))
        .collect()
}

fn relations(m: &FlatModel) -> Vec<&str> {
    m.events.relations.iter().map(|r| r.text.as_str()).collect()
}

fn messages(src: &str) -> Vec<String> {
    lowered(src)
        .unwrap_err()
        .into_iter()
        .map(|e| e.to_string())
        .collect()
}

const BALL: &str = "model Ball { param g = 9.81, e = 0.8; var h(init = 1.0), v(init = 0.0);
    equations { der(h) = v; der(v) = -g; when h < 0 { reinit(v, -e * pre(v)); } } }";

#[test]
fn a_when_clause_becomes_a_relation_a_mode_and_an_observed_value() {
    let m = lowered(BALL).unwrap();
    assert_eq!(
        equations(&m),
        [
            "der(h) = v",
            "der(v) = -g",
            "der($mode[h < 0]) = 0",
            "$difference[h < 0] = h",
            "$value[reinit(v)] = -e * v",
        ]
    );
    let r = &m.events.relations[0];
    assert_eq!(
        (
            r.text.as_str(),
            r.op,
            r.mode.as_str(),
            r.difference.as_str()
        ),
        ("h < 0", CmpOp::Lt, "$mode[h < 0]", "$difference[h < 0]")
    );
    assert_eq!(m.vars[2].init, Some(Expr::Const(0.0)), "modes start at 0");
    let w = &m.events.whens[0];
    assert_eq!(w.text, "h < 0");
    assert_eq!(w.condition, [EventTerm::Relation(0)]);
    assert_eq!(w.actions[0].state, "v");
    assert_eq!(w.actions[0].value, "$value[reinit(v)]");
    assert!(m.whens.is_empty());
}

#[test]
fn relations_on_variables_in_ifs_read_their_modes_and_equal_ones_share_one() {
    let m = lowered(
        "model M { param k = 2; var x(init = 0), y, z;
           equations { der(x) = if x > 1 && y < k { 1 } else { 0 }; y = if x > 1 { 2 } else { 3 }; z = x;
                       when x > 1 { reinit(x, 0); } } }",
    )
    .unwrap();
    assert_eq!(relations(&m), ["x > 1", "y < k"]);
    let eqs = equations(&m);
    assert_eq!(
        eqs[0],
        "der(x) = if ($mode[x > 1] > 0.5 && $mode[y < k] > 0.5) { 1 } else { 0 }"
    );
    assert_eq!(eqs[1], "y = if $mode[x > 1] > 0.5 { 2 } else { 3 }");
    assert_eq!(m.events.whens[0].condition, [EventTerm::Relation(0)]);
    assert!(eqs.contains(&"$difference[y < k] = y - k".to_owned()));
}

#[test]
fn no_event_and_time_only_relations_stay_literal() {
    let m = lowered(
        "model M { param t1 = 1; var x(init = 0), a, b, c;
           equations { der(x) = if time < t1 { 1 } else { 0 }; a = noEvent(if x > 0 { abs(x) } else { 0 });
                       b = if noEvent(x > 0 || x < -1) { 1 } else { 0 }; c = if time < x { 1 } else { 0 }; } }",
    )
    .unwrap();
    let eqs = equations(&m);
    assert_eq!(eqs[0], "der(x) = if time < t1 { 1 } else { 0 }");
    assert_eq!(eqs[1], "a = if x > 0 { abs(x) } else { 0 }");
    assert_eq!(eqs[2], "b = if (x > 0 || x < -1) { 1 } else { 0 }");
    // A comparison of time with a variable is a state event.
    assert_eq!(relations(&m), ["time < x"]);
}

#[test]
fn abs_sign_min_max_of_variables_become_ifs_on_relations() {
    let m = lowered(
        "model M { param p = 1; var x(init = 0), a, s, l, u, q;
           equations { der(x) = 1; a = abs(x); s = sign(x - 1); l = min(x, p); u = max(2 * x, p); q = abs(p); } }",
    )
    .unwrap();
    let eqs = equations(&m);
    assert_eq!(eqs[1], "a = if $mode[x >= 0] > 0.5 { x } else { -x }");
    assert_eq!(
        eqs[2],
        "s = if $mode[x - 1 > 0] > 0.5 { 1 } else { if $mode[x - 1 < 0] > 0.5 { -1 } else { 0 } }"
    );
    assert_eq!(eqs[3], "l = if $mode[x <= p] > 0.5 { x } else { p }");
    assert_eq!(
        eqs[4],
        "u = if $mode[2 * x >= p] > 0.5 { 2 * x } else { p }"
    );
    assert_eq!(
        eqs[5], "q = abs(p)",
        "a function of parameters makes no event"
    );
    assert_eq!(
        relations(&m),
        ["x >= 0", "x - 1 > 0", "x - 1 < 0", "x <= p", "2 * x >= p"]
    );
}

#[test]
fn relations_on_functions_of_time_are_state_events_and_time_itself_a_time_event() {
    let m = lowered(
        "model M { param w = 2, t0 = 1; var x(init = 0), u, a, b;
           equations { der(x) = u; u = if sin(w * time) > 0 { 1 } else { -1 };
                       a = if time >= t0 { 1 } else { 0 }; b = abs(time - t0); } }",
    )
    .unwrap();
    let eqs = equations(&m);
    assert_eq!(
        eqs[1],
        "u = if $mode[sin(w * time) > 0] > 0.5 { 1 } else { -1 }"
    );
    assert_eq!(eqs[2], "a = if time >= t0 { 1 } else { 0 }", "a time event");
    assert_eq!(
        eqs[3],
        "b = if $mode[time - t0 >= 0] > 0.5 { time - t0 } else { -(time - t0) }"
    );
    assert_eq!(relations(&m), ["sin(w * time) > 0", "time - t0 >= 0"]);
}

#[test]
fn when_conditions_are_postfix_over_relations_and_clocks() {
    let m = lowered(
        "model M { param T = 0.1; discrete var n(init = 1); var h(init = 1);
           equations { der(h) = -1; when (h < 0 || sample(T, 2 * T)) && !initial() { n = pre(n) + h; }
                       when terminal() { reinit(h, 0); } } }",
    )
    .unwrap();
    use EventTerm::*;
    assert_eq!(
        m.events.whens[0].condition,
        [Relation(0), Sample(0), Or, Initial, Not, And]
    );
    assert_eq!(
        m.events.whens[0].text,
        "(h < 0 || sample(T, 2 * T)) && !initial()"
    );
    assert_eq!(m.events.whens[1].condition, [Terminal]);
    assert_eq!(
        m.events.samples,
        [EventSample {
            text: "sample(T, 2 * T)".into(),
            start: "$sample[0].start".into(),
            interval: "$sample[0].interval".into()
        }]
    );
    assert_eq!(m.events.discrete, ["n"]);
    let eqs = equations(&m);
    for eq in [
        "der(n) = 0",
        "$sample[0].start = T",
        "$sample[0].interval = 2 * T",
        "$value[n] = n + h",
        "$value[reinit(h)] = 0",
    ] {
        assert!(eqs.contains(&eq.to_owned()), "{eq} in {eqs:?}");
    }
}

#[test]
fn components_and_bases_carry_their_whens_under_prefixed_names() {
    let m = lowered(&format!(
        "{BALL} model Base {{ discrete var k; var z(init = 0); equations {{ der(z) = 1; when z > 1 {{ k = k + 1; }} }} }}
         model Top {{ extends Base; b: Ball; }}"
    ))
    .unwrap();
    assert_eq!(relations(&m), ["z > 1", "b.h < 0"]);
    let targets: Vec<&str> = m
        .events
        .whens
        .iter()
        .map(|w| w.actions[0].state.as_str())
        .collect();
    assert_eq!(targets, ["k", "b.v"]);
    assert_eq!(m.events.relations[1].mode, "$mode[b.h < 0]");
    assert!(equations(&m).contains(&"$value[reinit(b.v)] = -b.e * b.v".to_owned()));
}

#[test]
fn pre_outside_when_is_the_value_of_a_state_or_discrete_variable() {
    let m = lowered(
        "model M { discrete var n; var x(init = 0), y; equations { der(x) = pre(x) + pre(n); y = x; } }",
    )
    .unwrap();
    assert_eq!(equations(&m)[0], "der(x) = x + n");
    let msgs =
        messages("model M { var x(init = 0), y; equations { der(x) = pre(y); y = 2 * x; } }");
    assert_eq!(msgs.len(), 1, "{msgs:?}");
    assert!(
        msgs[0].starts_with("`pre(y)`: `y` is neither a state nor a discrete variable"),
        "{msgs:?}"
    );
}

#[test]
fn misused_discrete_variables_and_statements_are_errors() {
    let msgs = messages(
        "model M { discrete var n, m; var x(init = 0), y;
           equations { n = x; der(m) = 1; der(x) = 1; y = x;
                       when x > 1 { reinit(n, 0); y = 2; } } }",
    );
    assert_eq!(msgs.len(), 4, "{msgs:?}");
    assert!(msgs[0].starts_with("`n` is a discrete variable: only a `when` clause assigns it"));
    assert!(msgs[1].starts_with("`der(m)`: `m` is a discrete variable"));
    assert!(msgs[2].starts_with("`n` is a discrete variable: assign it, `n = value;`"));
    assert!(msgs[3].starts_with("`y` is not a discrete variable"));
}

#[test]
fn one_variable_is_assigned_once_and_clocks_take_parameters() {
    let msgs = messages(
        "model M { discrete var n; var x(init = 0);
           equations { der(x) = 1; when x > 1 { n = 1; } when x > 2 { n = 2; }
                       when sample(x, 1) { reinit(x, 0); } } }",
    );
    assert_eq!(msgs.len(), 2, "{msgs:?}");
    assert!(
        msgs[0].starts_with("`n` is already assigned by `when x > 1`"),
        "{msgs:?}"
    );
    assert!(
        msgs[1].starts_with(
            "`sample(x, 1)`: the start of a clock must be an expression of parameters"
        ),
        "{msgs:?}"
    );
    let msgs = messages(
        "model M { var x(init = 0); equations { der(x) = if initial() { 1 } else { 0 }; } }",
    );
    assert_eq!(
        msgs,
        [
            "`initial()` can only be used in the condition of a `when` clause (`when initial() { .. }`)"
        ]
    );
    let msgs = messages("model M { var x(init = 0); equations { der(x) = sample(0, 1); } }");
    assert_eq!(
        msgs,
        [
            "`sample(start, interval)` can only be used in the condition of a `when` clause (`when sample(start, interval) { .. }`)"
        ]
    );
}

#[test]
fn floor_of_a_variable_reads_a_discrete_state_that_implicit_clauses_set() {
    let m = lowered(
        "model M { var x(init = 0.5), y, z(init = 0);
           equations { der(x) = 1; y = floor(x); der(z) = floor(x) + floor(2 * x); } }",
    )
    .unwrap();
    let eqs = equations(&m);
    assert_eq!(
        eqs[..11],
        [
            "der(x) = 1",
            "y = $floor[x]",
            "der(z) = $floor[x] + $floor[2 * x]",
            "der($floor[x]) = 0",
            "$value[$floor[x]] = floor(x)",
            "der($mode[x < $floor[x]]) = 0",
            "$difference[x < $floor[x]] = x - $floor[x]",
            "$value[$floor[x]].down = min(floor(x), $floor[x] - 1)",
            "der($mode[x >= $floor[x] + 1]) = 0",
            "$difference[x >= $floor[x] + 1] = x - ($floor[x] + 1)",
            "$value[$floor[x]].up = max(floor(x), $floor[x] + 1)",
        ],
    );
    assert_eq!(eqs.len(), 19, "equal calls share one state: {eqs:?}");
    assert!(
        eqs.contains(&"$value[$floor[2 * x]].up = max(floor(2 * x), $floor[2 * x] + 1)".to_owned())
    );
    assert_eq!(m.vars[3].name, "$floor[x]");
    assert_eq!(m.vars[3].init, Some(Expr::Const(0.0)));
    assert_eq!(m.events.discrete, ["$floor[x]", "$floor[2 * x]"]);
    use EventTerm::*;
    let clauses: Vec<(&str, &[EventTerm], &str, &str)> = m
        .events
        .whens
        .iter()
        .map(|w| {
            assert_eq!(w.actions.len(), 1);
            let a = &w.actions[0];
            (
                w.text.as_str(),
                &w.condition[..],
                a.state.as_str(),
                a.value.as_str(),
            )
        })
        .collect();
    assert_eq!(
        clauses[..3],
        [
            (
                "initial()",
                &[Initial][..],
                "$floor[x]",
                "$value[$floor[x]]"
            ),
            (
                "x < $floor[x]",
                &[Relation(0)],
                "$floor[x]",
                "$value[$floor[x]].down"
            ),
            (
                "x >= $floor[x] + 1",
                &[Relation(1)],
                "$floor[x]",
                "$value[$floor[x]].up"
            ),
        ]
    );
    assert_eq!(clauses.len(), 6);
    assert_eq!(clauses[5].0, "2 * x >= $floor[2 * x] + 1");
}

#[test]
fn ceil_of_time_is_a_discrete_state_whose_clauses_follow_the_users() {
    let m = lowered(
        "model M { discrete var n; var x(init = 0);
           equations { der(x) = ceil(time - x); when x > 1 { n = ceil(x); } } }",
    )
    .unwrap();
    let eqs = equations(&m);
    assert_eq!(eqs[0], "der(x) = $ceil[time - x]");
    assert!(
        eqs.contains(&"$value[n] = ceil(x)".to_owned()),
        "literal in a clause: {eqs:?}"
    );
    assert!(eqs.contains(&"$value[$ceil[time - x]] = ceil(time - x)".to_owned()));
    assert_eq!(
        relations(&m),
        [
            "x > 1",
            "time - x <= $ceil[time - x] - 1",
            "time - x > $ceil[time - x]"
        ]
    );
    assert_eq!(m.events.discrete, ["n", "$ceil[time - x]"]);
    let texts: Vec<&str> = m.events.whens.iter().map(|w| w.text.as_str()).collect();
    assert_eq!(
        texts,
        [
            "x > 1",
            "initial()",
            "time - x <= $ceil[time - x] - 1",
            "time - x > $ceil[time - x]"
        ]
    );
    assert!(eqs.contains(
        &"$value[$ceil[time - x]].down = min(ceil(time - x), $ceil[time - x] - 1)".to_owned()
    ));
    assert!(eqs.contains(
        &"$value[$ceil[time - x]].up = max(ceil(time - x), $ceil[time - x] + 1)".to_owned()
    ));
}

#[test]
fn floor_and_ceil_in_no_event_or_of_parameters_stay_literal() {
    let m = lowered(
        "model M { param p = 2.5; var x(init = 0), a, b, c;
           equations { der(x) = 1; a = noEvent(floor(x) + ceil(x)); b = floor(p) * ceil(2 * p); c = noEvent(if floor(x) > 1 { 1 } else { 0 }); } }",
    )
    .unwrap();
    let eqs = equations(&m);
    assert_eq!(
        eqs,
        [
            "der(x) = 1",
            "a = floor(x) + ceil(x)",
            "b = floor(p) * ceil(2 * p)",
            "c = if floor(x) > 1 { 1 } else { 0 }"
        ]
    );
    assert!(m.events.is_empty());
}
