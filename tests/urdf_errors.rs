//! Bad URDFs get a typed error that names the element; nothing panics.

use iivs::{Model, ModelError};

fn arm(joint_extra: &str, link2_inertial: &str, joint_type: &str) -> String {
    format!(
        r#"<robot name="t">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2">{link2_inertial}</link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="{joint_type}"><parent link="l1"/><child link="l2"/><origin xyz="0.2 0 0"/>
    {joint_extra}<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#
    )
}

const GOOD_INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;

#[test]
fn a_good_arm_loads_with_joints_in_depth_first_order() {
    let m =
        Model::from_urdf_str(&arm(r#"<axis xyz="0 0 1"/>"#, GOOD_INERTIAL, "revolute")).unwrap();
    assert_eq!(m.joint_names(), ["j1", "j2"]);
    assert_eq!(m.joints[1].parent, Some(0));
    assert!(m.frame_id("l2").is_some());
}

#[test]
fn depth_first_order_follows_file_order_of_children() {
    // base -> a -> a1, base -> b: depth-first gives a, a1, b.
    let urdf = r#"<robot name="t"><link name="base"/><link name="la"/><link name="la1"/><link name="lb"/>
      <joint name="a" type="continuous"><parent link="base"/><child link="la"/></joint>
      <joint name="b" type="prismatic"><parent link="base"/><child link="lb"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
      <joint name="a1" type="revolute"><parent link="la"/><child link="la1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      </robot>"#;
    let m = Model::from_urdf_str(urdf).unwrap();
    assert_eq!(m.joint_names(), ["a", "a1", "b"]);
    assert!(
        m.joints[0].limits.lower.is_infinite(),
        "continuous joints have no position limits"
    );
}

#[test]
fn urdf_1_2_omitted_limits_are_no_limits() {
    // URDF 1.2: an omitted position, effort or velocity limit means none (infinite).
    let text = arm("", GOOD_INERTIAL, "revolute")
        .replace(r#"<robot name="t">"#, r#"<robot name="t" version="1.2">"#)
        .replace(
            r#"<origin xyz="0.2 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>"#,
            r#"<origin xyz="0.2 0 0"/>
    <limit lower="-1"/>"#,
        );
    let m = Model::from_urdf_str(&text).unwrap();
    let l = m.joints[1].limits;
    assert_eq!((l.lower, l.upper), (-1.0, f64::INFINITY), "{text}");
    assert!(l.effort.is_infinite() && l.velocity.is_infinite());
    let e = err(&text.replace(r#"<limit lower="-1"/>"#, r#"<limit lower="inf"/>"#));
    assert!(e.contains("j2") && e.contains("finite"), "{e}");
}

fn err(text: &str) -> String {
    match Model::from_urdf_str(text) {
        Ok(_) => panic!("accepted a bad URDF:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn malformed_xml_is_a_parse_error() {
    let text = arm("", GOOD_INERTIAL, "revolute");
    let e = err(&text[..text.len() / 2]);
    assert!(e.contains("malformed URDF"), "{e}");
}

#[test]
fn missing_link_names_the_joint_and_link() {
    let text = arm("", GOOD_INERTIAL, "revolute")
        .replace(r#"<child link="l2"/>"#, r#"<child link="nowhere"/>"#);
    let e = err(&text);
    assert!(e.contains("j2") && e.contains("nowhere"), "{e}");
}

#[test]
fn several_roots_are_listed() {
    let text = arm("", GOOD_INERTIAL, "revolute").replace(
        "<link name=\"base\"/>",
        "<link name=\"base\"/><link name=\"stray\"/>",
    );
    let e = err(&text);
    assert!(
        e.contains("more than one root") && e.contains("stray"),
        "{e}"
    );
}

#[test]
fn a_cycle_is_reported() {
    let text = arm("", GOOD_INERTIAL, "revolute").replace(
        "</robot>",
        r#"<joint name="back" type="fixed"><parent link="l2"/><child link="base"/></joint></robot>"#,
    );
    let e = err(&text);
    assert!(e.contains("cycle"), "{e}");
}

#[test]
fn zero_axis_names_the_joint() {
    let e = err(&arm(r#"<axis xyz="0 0 0"/>"#, GOOD_INERTIAL, "revolute"));
    assert!(e.contains("j2") && e.contains("zero axis"), "{e}");
}

#[test]
fn negative_mass_names_the_link() {
    let e = err(&arm(
        "",
        &GOOD_INERTIAL.replace(r#"value="1""#, r#"value="-2""#),
        "revolute",
    ));
    assert!(e.contains("l2") && e.contains("negative mass"), "{e}");
}

#[test]
fn indefinite_inertia_is_rejected() {
    let e = err(&arm(
        "",
        &GOOD_INERTIAL.replace(r#"ixx="0.01""#, r#"ixx="-0.5""#),
        "revolute",
    ));
    assert!(
        e.contains("l2") && e.contains("positive semi-definite"),
        "{e}"
    );
}

#[test]
fn triangle_inequality_is_enforced() {
    let e = err(&arm(
        "",
        &GOOD_INERTIAL.replace(r#"izz="0.01""#, r#"izz="0.05""#),
        "revolute",
    ));
    assert!(e.contains("l2") && e.contains("triangle"), "{e}");
}

#[test]
fn non_finite_numbers_are_rejected() {
    for bad in ["NaN", "inf", "-inf"] {
        let text = arm("", GOOD_INERTIAL, "revolute").replace(
            r#"<origin xyz="0.2 0 0"/>"#,
            &format!(r#"<origin xyz="{bad} 0 0"/>"#),
        );
        let e = err(&text);
        assert!(e.contains("j2") && e.contains("finite"), "{bad}: {e}");
        let e = err(&arm(
            "",
            &GOOD_INERTIAL.replace(r#"value="1""#, &format!(r#"value="{bad}""#)),
            "revolute",
        ));
        assert!(e.contains("l2") && e.contains("finite"), "{bad}: {e}");
    }
}

#[test]
fn floating_and_planar_joints_are_refused_by_name() {
    for kind in ["floating", "planar"] {
        let e = err(&arm("", GOOD_INERTIAL, kind));
        assert!(e.contains("j2") && e.contains(kind), "{e}");
    }
}

#[test]
fn links_without_inertial_and_absent_meshes_load() {
    let text = arm(
        "",
        r#"<visual><geometry><mesh filename="package://nowhere/mesh.dae"/></geometry></visual>"#,
        "revolute",
    );
    let m = Model::from_urdf_str(&text).unwrap();
    assert_eq!(m.inertias[1].mass, 0.0);
    assert!(m.warnings.iter().any(|w| w.contains("massless")));
}

#[test]
fn file_errors_name_the_file() {
    let e = Model::from_urdf_file("/nonexistent/robot.urdf").unwrap_err();
    assert!(
        matches!(e, ModelError::Io { .. }) && e.to_string().contains("/nonexistent/robot.urdf")
    );
    let dir = std::env::temp_dir().join(format!("iivs-urdf-{}.urdf", std::process::id()));
    std::fs::write(
        &dir,
        arm(r#"<axis xyz="0 0 0"/>"#, GOOD_INERTIAL, "revolute"),
    )
    .unwrap();
    let e = Model::from_urdf_file(&dir).unwrap_err().to_string();
    std::fs::remove_file(&dir).ok();
    assert!(e.contains(dir.to_str().unwrap()) && e.contains("j2"), "{e}");
}

#[test]
fn mimic_joints_load_with_a_warning() {
    let text = arm(
        r#"<mimic joint="j1" multiplier="1"/>"#,
        GOOD_INERTIAL,
        "revolute",
    );
    let m = Model::from_urdf_str(&text).unwrap();
    assert_eq!(m.nv(), 2);
    assert!(
        m.warnings.iter().any(|w| w.contains("mimics")),
        "{:?}",
        m.warnings
    );
}

/// A root whose inertia is the legged robots' placeholder (all six entries 1e-6: moments 3e-6, 0,
/// 0), and a base-fixed antenna that is not even positive semi-definite (TIAGo's).
#[test]
fn bad_inertia_on_the_fixed_base_is_a_warning() {
    let text = arm("", GOOD_INERTIAL, "revolute").replace(
        r#"<link name="base"/>"#,
        r#"<link name="base"><inertial><mass value="1e-6"/>
    <inertia ixx="1e-6" ixy="1e-6" ixz="1e-6" iyy="1e-6" iyz="1e-6" izz="1e-6"/></inertial></link>
  <link name="antenna"><inertial><mass value="1e-6"/>
    <inertia ixx="3.5e-8" ixy="0" ixz="0" iyy="3.5e-8" iyz="0" izz="-3.5e-8"/></inertial></link>
  <joint name="fix" type="fixed"><parent link="base"/><child link="antenna"/></joint>"#,
    );
    let m = Model::from_urdf_str(&text).unwrap();
    assert_eq!(m.nv(), 2);
    let on_base = |link: &str, what: &str| {
        m.warnings.iter().any(|w| {
            w.contains(&format!("link '{link}'"))
                && w.contains(what)
                && w.contains("fixed to the base")
        })
    };
    assert!(on_base("base", "triangle"), "{:?}", m.warnings);
    assert!(
        on_base("antenna", "positive semi-definite"),
        "{:?}",
        m.warnings
    );
}

/// A placeholder inertia on a small link fixed to a moving one: the body is physical, so the
/// link is a warning; the same link alone on its joint is refused.
#[test]
fn a_link_breaking_the_triangle_inequality_is_judged_with_its_body() {
    let placeholder = r#"<inertial><mass value="0.05"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.01"/></inertial>"#;
    let text = arm("", GOOD_INERTIAL, "revolute").replace(
        "</robot>",
        &format!(
            r#"<link name="tip">{placeholder}</link>
  <joint name="tip_fix" type="fixed"><parent link="l2"/><child link="tip"/></joint>
</robot>"#
        ),
    );
    let m = Model::from_urdf_str(&text).unwrap();
    assert!(
        m.warnings
            .iter()
            .any(|w| w.contains("link 'tip'") && w.contains("triangle") && w.contains("'j2'")),
        "{:?}",
        m.warnings
    );
    let e = err(&arm("", placeholder, "revolute"));
    assert!(e.contains("l2") && e.contains("triangle"), "{e}");
}

/// Round-off in a point-like link's inertia (iCub's `-5.42101e-20` = `-2^-64`) is no defect.
#[test]
fn float_noise_in_a_point_like_inertia_is_round_off() {
    let noisy = r#"<inertial><mass value="0.5"/><origin xyz="0 0 0.03"/><inertia ixx="-5.42101e-20" ixy="0" ixz="0" iyy="-5.42101e-20" iyz="0" izz="0"/></inertial>"#;
    let m = Model::from_urdf_str(&arm("", noisy, "revolute")).unwrap();
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
}

/// `<texture />` without `filename` (iCub, Romeo) is ignored, and errors after it keep their line.
#[test]
fn a_texture_without_filename_loads_and_lines_stay_right() {
    let visual = r#"<visual><geometry><box size="1 1 1"/></geometry>
    <material name="metal">
      <texture />
      <color rgba="0 0 0 1"/></material></visual>"#;
    let text = arm("", GOOD_INERTIAL, "revolute")
        .replace(r#"<link name="l2">"#, &format!(r#"<link name="l2">{visual}"#))
        .replace(
            "<robot name=\"t\">",
            "<robot name=\"t\">\n  <material name=\"grey\"><texture/><color rgba=\"1 1 1 1\"/></material>",
        );
    let m = Model::from_urdf_str(&text).unwrap();
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    // A link urdf-rs rejects (a mass without value), below the textures: named at its start.
    let bad = text.replace(r#"<mass value="1"/><inertia"#, r#"<mass/><inertia"#);
    let line = bad
        .lines()
        .position(|l| l.contains(r#"<link name="l2">"#))
        .unwrap()
        + 1;
    let e = err(&bad);
    assert!(e.contains(&format!("link 'l2' (line {line})")), "{e}");
}

/// A zero effort or velocity limit is a warning whose wording needs no generated article ("a
/// effort limit").
#[test]
fn zero_effort_and_velocity_limits_are_warned_about_in_plain_words() {
    let text = arm(r#"<axis xyz="0 0 1"/>"#, GOOD_INERTIAL, "revolute").replace(
        r#"<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#,
        r#"<limit lower="-1" upper="1" effort="0" velocity="0"/></joint>
</robot>"#,
    );
    let m = Model::from_urdf_str(&text).unwrap();
    for what in ["effort", "velocity"] {
        let said = format!("joint 'j2': the URDF's {what} limit of 0 is read as no {what} limit");
        assert!(m.warnings.contains(&said), "{:?}", m.warnings);
    }
    assert!(!m.warnings.iter().any(|w| w.contains("a effort")));
}

/// A revolute or prismatic joint without `<limit>` loads (as Pinocchio does) unlimited, with a
/// warning that names it; `<limit>` of zeros is not taken for a missing one.
#[test]
fn a_missing_limit_on_a_revolute_or_prismatic_joint_is_a_warning() {
    let limit = r#"<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;
    for kind in ["revolute", "prismatic"] {
        let text =
            arm(r#"<axis xyz="0 0 1"/>"#, GOOD_INERTIAL, kind).replace(limit, "</joint>\n</robot>");
        let m = Model::from_urdf_str(&text).unwrap();
        let l = m.joints[1].limits;
        assert!(l.lower.is_infinite() && l.upper.is_infinite() && l.effort.is_infinite());
        let said = format!("joint 'j2' ({kind}) has no <limit>");
        assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
        assert!(m.warnings[0].starts_with(&said), "{:?}", m.warnings);
    }
    let zeros = arm(r#"<axis xyz="0 0 1"/>"#, GOOD_INERTIAL, "revolute").replace(
        limit,
        r#"<limit lower="0" upper="0" effort="0" velocity="0"/></joint>
</robot>"#,
    );
    let m = Model::from_urdf_str(&zeros).unwrap();
    assert!(
        !m.warnings.iter().any(|w| w.contains("<limit>")),
        "{:?}",
        m.warnings
    );
    // A continuous joint needs no <limit>.
    let text = arm("", GOOD_INERTIAL, "continuous").replace(limit, "</joint>\n</robot>");
    assert!(Model::from_urdf_str(&text).unwrap().warnings.is_empty());
}

/// Finite numbers whose products overflow double precision (a centre of mass 1e200 m out, a
/// mass of 1e308 kg 10 m from its joint, joint offsets of 1e300 m) would give an inertia of
/// inf or NaN in every algorithm: `iivs bounds` reported m_max = 0 for them. They are refused
/// naming the link or joint; a heavy but representable arm still loads.
#[test]
fn numbers_whose_dynamics_overflow_are_refused_by_name() {
    let inertial = |mass: &str, x: &str| {
        format!(
            r#"<inertial><mass value="{mass}"/><origin xyz="{x} 0 0"/>
            <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#
        )
    };
    for (mass, x) in [("1", "1e200"), ("1e308", "10"), ("1e120", "0")] {
        let e = err(&arm(
            r#"<axis xyz="0 0 1"/>"#,
            &inertial(mass, x),
            "revolute",
        ));
        assert!(
            e.contains("link 'l2'") && e.contains("1e100"),
            "mass {mass} at {x}: {e}"
        );
    }
    let far = arm(r#"<axis xyz="0 0 1"/>"#, GOOD_INERTIAL, "revolute")
        .replace(r#"<origin xyz="0.2 0 0"/>"#, r#"<origin xyz="1e300 0 0"/>"#);
    let e = err(&far);
    assert!(e.contains("joint 'j2'") && e.contains("1e100"), "{e}");
    // A fixed tip beyond the range names its joint too.
    let tip = arm(r#"<axis xyz="0 0 1"/>"#, GOOD_INERTIAL, "revolute").replace(
        "</robot>",
        r#"<link name="tip"/><joint name="jt" type="fixed"><parent link="l2"/><child link="tip"/>
        <origin xyz="0 -1e200 0"/></joint></robot>"#,
    );
    let e = err(&tip);
    assert!(e.contains("joint 'jt'") && e.contains("1e100"), "{e}");
    // Heavy, far and still representable: loads, and its mass matrix is the closed form.
    let heavy = arm(
        r#"<axis xyz="0 0 1"/>"#,
        &inertial("1e6", "1e3"),
        "revolute",
    );
    let m = Model::from_urdf_str(&heavy).unwrap();
    let mut data = iivs::Data::new(&m);
    let mm = iivs::algorithms::crba(&m, &mut data, &[0.0, 0.0]).unwrap();
    // M_22 = izz + m x^2 about joint 2.
    let expected = 0.01 + 1e6 * 1e6;
    assert!((mm[(1, 1)] - expected).abs() < 1e-12 * expected, "{mm}");
}
