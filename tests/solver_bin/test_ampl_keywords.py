"""Every keyword of Ipopt 3.11's own AMPL driver (the list its AmplTNLP registers with ASL) is taken by the
bundled driver with the same meaning: an Ipopt option under its own name or a synonym (``outlev``,
``maxit``), or one of AMPL's (``wantsol``, ``halt_on_ampl_error``); and an option's value out of range is
reported in one line that names the valid values."""
from __future__ import annotations

import math
import re
import shutil

import pytest

import nlgen
from sb_common import FIXTURES, read_sol, run

# keyword -> (the Ipopt option it sets, a value valid in Ipopt 3.11 that still solves hs071)
IPOPT_311_KEYWORDS = {
    "print_level": ("print_level", "3"), "outlev": ("print_level", "2"),
    "print_user_options": ("print_user_options", "yes"),
    "print_options_documentation": ("print_options_documentation", "no"),
    "file_print_level": ("file_print_level", "3"),
    "tol": ("tol", "1e-7"), "max_iter": ("max_iter", "50"), "maxit": ("max_iter", "60"),
    "max_cpu_time": ("max_cpu_time", "100"), "compl_inf_tol": ("compl_inf_tol", "1e-3"),
    "dual_inf_tol": ("dual_inf_tol", "0.5"), "constr_viol_tol": ("constr_viol_tol", "1e-3"),
    "acceptable_tol": ("acceptable_tol", "1e-5"), "acceptable_compl_inf_tol": ("acceptable_compl_inf_tol", "1e-2"),
    "acceptable_dual_inf_tol": ("acceptable_dual_inf_tol", "1e9"),
    "acceptable_constr_viol_tol": ("acceptable_constr_viol_tol", "1e-2"),
    "diverging_iterates_tol": ("diverging_iterates_tol", "1e19"),
    "obj_scaling_factor": ("obj_scaling_factor", "2"), "nlp_scaling_method": ("nlp_scaling_method", "gradient-based"),
    "nlp_scaling_max_gradient": ("nlp_scaling_max_gradient", "50"),
    "bound_relax_factor": ("bound_relax_factor", "1e-9"), "honor_original_bounds": ("honor_original_bounds", "yes"),
    "mu_strategy": ("mu_strategy", "adaptive"), "mu_oracle": ("mu_oracle", "probing"), "mu_max": ("mu_max", "1e4"),
    "mu_init": ("mu_init", "0.01"), "bound_frac": ("bound_frac", "0.02"), "bound_push": ("bound_push", "0.02"),
    "slack_bound_frac": ("slack_bound_frac", "0.02"), "slack_bound_push": ("slack_bound_push", "0.02"),
    "bound_mult_init_val": ("bound_mult_init_val", "2"), "constr_mult_init_max": ("constr_mult_init_max", "500"),
    "alpha_for_y": ("alpha_for_y", "full"), "max_soc": ("max_soc", "2"),
    "watchdog_shortened_iter_trigger": ("watchdog_shortened_iter_trigger", "5"),
    "expect_infeasible_problem": ("expect_infeasible_problem", "no"),
    "required_infeasibility_reduction": ("required_infeasibility_reduction", "0.8"),
    "warm_start_init_point": ("warm_start_init_point", "no"),
    "warm_start_bound_push": ("warm_start_bound_push", "1e-3"),
    "warm_start_mult_bound_push": ("warm_start_mult_bound_push", "1e-3"),
    "hessian_approximation": ("hessian_approximation", "exact"), "linear_solver": ("linear_solver", "mumps"),
    "linear_system_scaling": ("linear_system_scaling", "none"),
    "linear_scaling_on_demand": ("linear_scaling_on_demand", "yes"),
    "max_refinement_steps": ("max_refinement_steps", "5"), "min_refinement_steps": ("min_refinement_steps", "1"),
    "ma27_pivtol": ("ma27_pivtol", "1e-6"), "ma27_pivtolmax": ("ma27_pivtolmax", "0.01"),
    "ma57_pivtol": ("ma57_pivtol", "1e-6"), "ma57_pivtolmax": ("ma57_pivtolmax", "0.01"),
    "ma57_pivot_order": ("ma57_pivot_order", "4"),
    "pardiso_matching_strategy": ("pardiso_matching_strategy", "complete+2x2"),
}
# The rest of that list: what the driver does with them is checked by behaviour below.
AMPL_KEYWORDS = ("output_file", "option_file_name", "wantsol", "halt_on_ampl_error")


def user_options(stdout: str) -> dict[str, str]:
    """Ipopt's "List of user-set options" (print_user_options=yes): name -> value as Ipopt holds it, used or not."""
    return dict(re.findall(r"^\s*(\w+) = (\S+)\s+(?:yes|no)$", stdout, re.M))


def same_value(held: str, given: str) -> bool:
    try:
        return math.isclose(float(held), float(given))
    except ValueError:
        return held == given


@pytest.fixture
def hs071(tmp_path):
    shutil.copyfile(FIXTURES / "hs071.nl", tmp_path / "p.nl")
    return tmp_path / "p.nl"


@pytest.mark.parametrize("keyword", sorted(IPOPT_311_KEYWORDS))
def test_each_keyword_reaches_ipopt_as_its_option(driver, hs071, keyword):
    option, value = IPOPT_311_KEYWORDS[keyword]
    r = run(driver, hs071, "-AMPL", "sb=yes", "print_user_options=yes", f"{keyword}={value}")
    assert r.returncode == 0, r.stderr
    held = user_options(r.stdout)
    assert option in held and same_value(held[option], value), (keyword, held)
    assert read_sol(hs071.with_suffix(".sol")).solve_result_num == 0


def test_the_ampl_keywords(driver, hs071, tmp_path):
    """output_file and option_file_name as Ipopt reads them, wantsol as ASL does."""
    sol = hs071.with_suffix(".sol")
    log = tmp_path / "ipopt.out"
    r = run(driver, hs071, "-AMPL", "sb=yes", "print_level=0", "file_print_level=5", f"output_file={log}")
    assert r.returncode == 0 and "EXIT: Optimal Solution Found." in log.read_text() and "EXIT" not in r.stdout
    (tmp_path / "short.opt").write_text("max_iter 1\n")
    run(driver, "p.nl", "-AMPL", "sb=yes", "print_level=0", "option_file_name=short.opt", cwd=tmp_path)
    assert read_sol(sol).solve_result_num == 400
    r = run(driver, hs071, "-AMPL", "sb=yes", "print_level=0", "wantsol=9")
    assert r.returncode == 0 and "Optimal Solution Found" not in r.stdout and read_sol(sol).solve_result_num == 0
    assert set(AMPL_KEYWORDS) | set(IPOPT_311_KEYWORDS) <= set(line.split()[0] for line in
                                                               run(driver, "-=").stdout.splitlines() if line)


def test_maxit_is_max_iter(driver, hs071):
    r = run(driver, hs071, "-AMPL", "sb=yes", "print_level=0", "maxit=1")
    assert r.returncode == 0 and read_sol(hs071.with_suffix(".sol")).solve_result_num == 400


def domain_error_spec() -> nlgen.NLSpec:
    """min (x + 5)^2 s.t. log(x) >= -100 from x = 4: the first full step lands at x < 0, where log fails."""
    return nlgen.NLSpec("logdomain", 1, [-math.inf], [math.inf], {0: 4.0},
                        [nlgen.Row(nlgen.parse("o43 v0"), lo=-100.0)], obj=nlgen.Row(nlgen.parse("o5 o0 v0 n5 n2")))


def test_halt_on_ampl_error(driver, tmp_path):
    """no (the default): Ipopt cuts the step back and solves; yes: the first evaluation error ends the
    run with a message, exit status 1 and no .sol, as ASL ends Ipopt's own driver."""
    nl = tmp_path / "logdomain.nl"
    nlgen.write(domain_error_spec(), nl)
    sol = tmp_path / "logdomain.sol"
    r = run(driver, nl, "-AMPL", "sb=yes", "halt_on_ampl_error=no")
    assert r.returncode == 0 and "Warning: Cutting back alpha due to evaluation error" in r.stdout
    assert read_sol(sol).solve_result_num == 0
    sol.unlink()
    r = run(driver, nl, "-AMPL", "sb=yes", "halt_on_ampl_error=yes")
    assert r.returncode == 1 and "can't evaluate constraint 0: nan (halt_on_ampl_error=yes)" in r.stderr
    assert not sol.exists()
    r = run(driver, nl, "-AMPL", "sb=yes", "halt_on_ampl_error=maybe")
    assert r.returncode == 1 and "halt_on_ampl_error must be yes or no" in r.stderr and not sol.exists()


@pytest.mark.parametrize("word, valid", [
    ("linear_solver=foo", "valid values: ma27, ma57, ma77, ma86, ma97, pardiso, wsmp, mumps, custom, ldlt"),
    ("mu_strategy=bogus", "valid values: monotone, adaptive"),
    ("tol=-1", "valid range: 0 < value"),
    ("max_iter=-3", "valid range: 0 <= value")])
def test_a_value_out_of_range_is_one_line_naming_the_valid_ones(driver, hs071, word, valid):
    r = run(driver, hs071, "-AMPL", "sb=yes", word)
    assert r.returncode == 1 and not hs071.with_suffix(".sol").exists()
    assert r.stdout.strip() == "" and len(r.stderr.strip().splitlines()) == 1 and valid in r.stderr, (r.stdout, r.stderr)
