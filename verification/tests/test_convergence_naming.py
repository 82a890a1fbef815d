"""The convergence study's output naming: a --variant study (MPS operator variants) writes its own
files, so that it never overwrites the default study's."""
from verification.convergence import output_stem, parse_variants


def test_default_study_keeps_its_name():
    assert output_stem("steel_plate", "mps", []) == "convergence_steel_plate_mps"


def test_variant_study_gets_the_option_in_its_name():
    assert output_stem("steel_plate", "mps", ["variant=seed,corrected"]) == "convergence_steel_plate_mps_variant"
    assert output_stem("cfrp_plate", "mps", ["variant=seed", "rotation=polar,bond"]) == \
        "convergence_cfrp_plate_mps_variant_rotation"
    assert output_stem("steel_plate", "mps", ["variant=a", "variant=b"]) == "convergence_steel_plate_mps_variant"


def test_parse_variants_labels():
    assert parse_variants(["variant=seed,drp"]) == [("variant=seed", ("--variant", "seed")),
                                                    ("variant=drp", ("--variant", "drp"))]


def test_parse_variants_combines_options():
    got = parse_variants(["variant=drp,lsmps", "boundary=cell,face"])
    assert got == [("variant=drp boundary=cell", ("--variant", "drp", "--boundary", "cell")),
                   ("variant=drp boundary=face", ("--variant", "drp", "--boundary", "face")),
                   ("variant=lsmps boundary=cell", ("--variant", "lsmps", "--boundary", "cell")),
                   ("variant=lsmps boundary=face", ("--variant", "lsmps", "--boundary", "face"))]
    assert parse_variants(["variant=a", "variant=b,a"]) == [("variant=a", ("--variant", "a")),
                                                             ("variant=b", ("--variant", "b"))]


def test_report_labels_a_face_lattice_run_beside_its_variant():
    from verification.page.report import mps_variant_label
    assert mps_variant_label(()) == "seed"
    assert mps_variant_label(("--variant", "drp")) == "drp"
    assert mps_variant_label(("--variant", "drp", "--boundary", "cell")) == "drp"
    assert mps_variant_label(("--variant", "drp", "--boundary", "face")) == "drp/face"
    assert mps_variant_label(("--boundary", "face", "--variant", "lsmps")) == "lsmps/face"
    assert mps_variant_label(("--variant", "drp", "--boundary", "face", "--stabilisation", "axis")) == "drp/face/axis"
    assert mps_variant_label(("--variant", "drp", "--stabilisation", "isotropic")) == "drp"
    assert mps_variant_label(("--rotation", "bond")) is None
    assert mps_variant_label(("--variant",)) is None
