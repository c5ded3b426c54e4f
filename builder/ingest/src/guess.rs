//! A first draft of a `--joint-map` file from a rig's joint names (`mograph joint-map`).
//!
//! Names are matched by the words rigs use for each bone (thigh, calf, forearm, ...) and
//! a side marker (left, `L_`, `_l`, ...). It is a draft for a person to check, never used
//! by a build on its own: a wrong guess would map a graph silently wrong.

use super::canonical::{bare, JOINTS};
use super::Skeleton;

/// The words of a name (split at anything not a letter or digit), in their own case.
fn words(name: &str) -> impl Iterator<Item = &str> {
    name.split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|w| !w.is_empty())
}

/// A side glued to the front of a camel-case word: `LThigh`, `RHipJoint` (not `LowerBack`,
/// not an all-capitals `ROOT`).
fn glued_side(word: &str) -> Option<bool> {
    let side = match word.as_bytes().first()? {
        b'L' => true,
        b'R' => false,
        _ => return None,
    };
    let rest = &word[1..];
    (rest.starts_with(|c: char| c.is_ascii_uppercase())
        && rest.contains(|c: char| c.is_ascii_lowercase()))
    .then_some(side)
}

/// Which side a joint name marks: `Some(true)` left, `Some(false)` right, `None` neither.
/// `LeftArm`, `L_Thigh`, `thigh_l`, `Bip01 L Calf`, `thigh.L`, `LThigh`, `Bone_LThigh`.
fn side(name: &str) -> Option<bool> {
    let lower = name.to_ascii_lowercase();
    if lower.contains("left") {
        return Some(true);
    }
    if lower.contains("right") {
        return Some(false);
    }
    words(name).find_map(|w| match w {
        "l" | "L" => Some(true),
        "r" | "R" => Some(false),
        _ => glued_side(w),
    })
}

/// The name in lower case with its side marker and everything not a letter or digit taken
/// out: `Bone_LThigh` → `bonethigh`, `LeftUpLeg` → `upleg`.
fn stem(name: &str) -> String {
    words(name)
        .filter(|w| !matches!(*w, "l" | "L" | "r" | "R"))
        .map(|w| {
            let w = if glued_side(w).is_some() { &w[1..] } else { w };
            w.to_ascii_lowercase()
                .replace("left", "")
                .replace("right", "")
        })
        .collect()
}

/// How well a joint's stem names each canonical bone (higher is better, 0 not at all).
/// A stem may carry a rig's own prefix (`bone_leftleg` → `boneleg`), so whole-word names
/// are matched at the end.
fn score(canonical: &str, stem: &str) -> u32 {
    let has = |w: &str| stem.contains(w);
    let ends = |w: &str| stem.ends_with(w);
    let upper_leg = has("thigh") || has("upleg") || has("upperleg");
    let lower_arm = has("forearm") || has("lowerarm");
    match canonical {
        "Hips" => {
            if has("hips") || has("pelvis") {
                3
            } else {
                u32::from(ends("hip") || ends("root"))
            }
        }
        "UpLeg" => {
            if upper_leg {
                3
            } else {
                u32::from(ends("hip") || ends("hipjoint"))
            }
        }
        "Leg" if upper_leg => 0,
        "Leg" => {
            if has("calf") || has("shin") || has("knee") || has("lowerleg") {
                3
            } else {
                u32::from(ends("leg")) * 2
            }
        }
        "Foot" => u32::from(has("foot") || has("ankle")) * 3,
        "Arm" if lower_arm => 0,
        "Arm" => {
            if has("upperarm") || ends("arm") || has("humerus") {
                3
            } else {
                u32::from(ends("shoulder"))
            }
        }
        "ForeArm" => u32::from(lower_arm || has("elbow")) * 3,
        "Hand" => u32::from((has("hand") || has("wrist")) && !has("end")) * 3,
        _ => 0,
    }
}

/// Drafts a map: per canonical joint (in [`JOINTS`] order) the source joint guessed for it,
/// or `None` where nothing fits.
pub fn guess(skel: &Skeleton) -> Vec<Option<String>> {
    let names: Vec<&str> = skel.names.iter().map(String::as_str).collect();
    let stems: Vec<String> = names.iter().map(|n| stem(bare(n))).collect();
    let sides: Vec<Option<bool>> = names.iter().map(|n| side(bare(n))).collect();
    // The best-scoring joint of a bone on a side (the first on ties: parents come first).
    let best = |bone: &str, want: Option<bool>| -> Option<usize> {
        let mut top: Option<(usize, u32)> = None;
        for (i, st) in stems.iter().enumerate() {
            let s = score(bone, st);
            if s > 0 && sides[i] == want && top.is_none_or(|(_, t)| s > t) {
                top = Some((i, s));
            }
        }
        top.map(|(i, _)| i)
    };
    // The trunk: joints with no side whose stem names the spine, chest, neck or head, in
    // file order (parents before children in every reader).
    let trunk = |words: &[&str]| -> Vec<usize> {
        (0..names.len())
            .filter(|&i| sides[i].is_none() && words.iter().any(|w| stems[i].contains(w)))
            .filter(|&i| !stems[i].contains("end") && !stems[i].contains("top"))
            .collect()
    };
    let spines = trunk(&["spine", "back", "chest", "torso", "thorax"]);
    let necks = trunk(&["neck"]);
    let heads = trunk(&["head"]);
    let hips = best("Hips", None).or_else(|| (!names.is_empty()).then_some(0));
    let name = |i: Option<usize>| i.map(|i| names[i].to_string());
    JOINTS
        .iter()
        .map(|j| {
            let (left, bone) = match j.strip_prefix("Left") {
                Some(b) => (Some(true), b),
                None => (
                    j.strip_prefix("Right").map(|_| false),
                    j.trim_start_matches("Right"),
                ),
            };
            match *j {
                "Hips" => name(hips),
                "Spine" => name(spines.first().copied()),
                // The highest trunk joint below the neck.
                "Thorax" => name(spines.get(1..).and_then(|s| s.last().copied())),
                "Neck" => name(necks.first().copied()),
                "Head" => name(heads.first().copied()),
                _ => name(best(bone, left)),
            }
        })
        .collect()
}

/// The draft as a map file: a line per canonical joint (`?` where nothing was guessed, which
/// the parser refuses until it is filled in), then the rig's joints for reference.
pub fn template(skel: &Skeleton, source: &str) -> String {
    let mut out = format!(
        "# Joint map drafted from the joint names of {source}: check every line\n\
         # (canonical joint = the joint at the start of that bone; `A + B` for a midpoint).\n"
    );
    for (canonical, src) in JOINTS.iter().zip(guess(skel)) {
        match src {
            Some(s) => out += &format!("{canonical} = {s}\n"),
            None => out += &format!("{canonical} = ?   # no guess: name a joint\n"),
        }
    }
    out += &format!("# the rig's {} joints:\n", skel.len());
    for (n, p) in skel.names.iter().zip(&skel.parents) {
        let parent = p
            .and_then(|p| skel.names.get(p))
            .map_or("-", String::as_str);
        out += &format!("#   {n} (parent {parent})\n");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::canonical::tests::{check_standing_rig, load_rig, rig_bvh, RIG, UNREAL};
    use crate::canonical::{to_canonical, JointMap};

    /// The draft of a rig's names, filled in completely, maps the standing rig joint for
    /// joint where the hand-written tables do.
    fn drafts_the_rig(names: &[&str]) {
        let text = rig_bvh(names);
        let m = load_rig(&text, None).unwrap();
        let draft = template(&m.skeleton, "rig.bvh");
        assert!(!draft.contains("= ?"), "a joint left unguessed:\n{draft}");
        let map = JointMap::parse(&draft).unwrap_or_else(|e| panic!("{e}:\n{draft}"));
        check_standing_rig(&to_canonical(&load_rig(&text, Some(map)).unwrap()).unwrap());
    }

    #[test]
    fn drafts_common_rigs() {
        let humanik: Vec<&str> = RIG.iter().map(|r| r.0).collect();
        drafts_the_rig(&humanik);
        drafts_the_rig(&UNREAL);
        // No table knows these: prefixed Unreal names, and 3ds Max Biped names (with the
        // spaces Biped puts in them).
        for names in [&UNREAL[..], &humanik] {
            let bone: Vec<String> = names.iter().map(|n| format!("Bone_{n}")).collect();
            drafts_the_rig(&bone.iter().map(String::as_str).collect::<Vec<_>>());
        }
        let biped = [
            "Bip01 Pelvis",
            "Bip01 L Thigh",
            "Bip01 L Calf",
            "Bip01 L Foot",
            "Bip01 L Toe0",
            "Bip01 R Thigh",
            "Bip01 R Calf",
            "Bip01 R Foot",
            "Bip01 R Toe0",
            "Bip01 Spine",
            "Bip01 Spine1",
            "Bip01 Spine2",
            "Bip01 Neck",
            "Bip01 Head",
            "Bip01 L Clavicle",
            "Bip01 L UpperArm",
            "Bip01 L Forearm",
            "Bip01 L Hand",
            "Bip01 R Clavicle",
            "Bip01 R UpperArm",
            "Bip01 R Forearm",
            "Bip01 R Hand",
        ];
        drafts_the_rig(&biped);
        // Sides glued to the word (`LThigh`) and dotted (`thigh.L`).
        let glued = [
            "Root",
            "LThigh",
            "LShin",
            "LFoot",
            "LToe",
            "RThigh",
            "RShin",
            "RFoot",
            "RToe",
            "Spine",
            "Spine1",
            "Chest",
            "Neck",
            "Head",
            "LClavicle",
            "LUpperArm",
            "LForeArm",
            "LHand",
            "RClavicle",
            "RUpperArm",
            "RForeArm",
            "RHand",
        ];
        drafts_the_rig(&glued);
        let prefixed: Vec<String> = glued.iter().map(|n| format!("Bone_{n}")).collect();
        drafts_the_rig(&prefixed.iter().map(String::as_str).collect::<Vec<_>>());
        let dotted: Vec<String> = UNREAL
            .iter()
            .map(|n| n.replace("_l", ".L").replace("_r", ".R"))
            .collect();
        drafts_the_rig(&dotted.iter().map(String::as_str).collect::<Vec<_>>());
    }

    #[test]
    fn what_cannot_be_guessed_is_left_for_a_person() {
        let names: Vec<String> = (0..22).map(|i| format!("joint{i}")).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let m = load_rig(&rig_bvh(&names), None).unwrap();
        let draft = template(&m.skeleton, "rig.bvh");
        // The root is the hips' fallback; every limb is left open, and the parser says so.
        assert!(draft.contains("Hips = joint0\n"), "{draft}");
        assert!(draft.contains("LeftForeArm = ?"), "{draft}");
        assert!(draft.contains("#   joint16 (parent joint15)"), "{draft}");
        let e = JointMap::parse(&draft).unwrap_err();
        assert!(e.contains("name the source joint"), "{e}");
    }
}
