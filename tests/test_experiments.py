"""synthesis.experiments against seeds 001 (Table 6) and 003 (Tables 2-3, eq. (4), optimum),
and against independent computations (numpy least squares, leave-one-out refits, closed forms).
"""
from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pandas as pd
import pytest
from statsmodels.stats.anova import anova_lm

from synthesis.errors import InputError
from synthesis.experiments import (
    CategoricalFactor,
    CodedPolynomial,
    Factor,
    box_behnken,
    central_composite,
    comprehensive_score,
    desirability_larger,
    desirability_smaller,
    fit_response_surface,
    normalise_larger,
    normalise_smaller,
    optimise,
    optimise_surface,
    overall_desirability,
    randomised,
    reduce_model,
    significant_terms,
    solve_missing_response,
    three_level_factorial,
)
from synthesis.experiments import command
from synthesis.experiments.figures import surface_figure
from synthesis.experiments import published
from synthesis.experiments.published import (
    SEED001_FACTORS,
    SEED003_FACTORS,
    seed001_table5,
    seed003_table2,
)

# Printed in seed 003 and typed here from the paper (expected values are not taken from the
# package under test): eq. (4) in coded units, and the score 62.15 of Table 2's row 17.
SEED003_EQ4 = {
    "Y1": {"1": 15.2, "A": -1.5, "B": -4.5, "C": -2.5, "AB": 1.25, "AC": 1.25,
           "A^2": -1.48, "B^2": 1.02, "C^2": 1.53},
    "Y2": {"1": 1.13, "A": -0.1162, "B": -0.24, "C": -0.0563, "AB": -0.075, "BC": 0.035,
           "A^2": 0.1313, "B^2": 0.0437, "C^2": 0.0813},
    "Y3": {"1": 94.8, "A": -2.25, "B": -4.25, "C": -1.0, "AB": -1.5, "A^2": -2.15},
}
SEED003_ROW17_SCORE = 62.15


def test_the_package_carries_the_printed_eq4_and_row17_score():
    assert published.SEED003_EQ4 == SEED003_EQ4
    assert published.SEED003_ROW17_SCORE == SEED003_ROW17_SCORE

# ----------------------------------------------------------------- published numbers

# Seed 001 Table 6 (Design-Expert 13): code -> (sum of squares, df, F, p as printed)
TABLE6 = {
    "A": (80423.22, 1, 252.46, "<0.0001"),
    "B": (10582.7, 1, 33.22, "<0.0001"),
    "C": (14145.9, 2, 22.2, "<0.0001"),
    "AB": (112.12, 1, 0.35, "0.5593"),
    "AC": (5052.37, 2, 7.93, "0.0027"),
    "BC": (642.23, 2, 1.01, "0.3819"),
    "A^2": (2718.67, 1, 8.53, "0.0082"),
    "B^2": (537.02, 1, 1.69, "0.2082"),
    "ABC": (324.26, 2, 0.51, "0.6084"),
    "A^2C": (1367.6, 2, 2.15, "0.1418"),
    "B^2C": (1807.85, 2, 2.84, "0.0811"),
}
TABLE6_MODEL = dict(df=17, ms=6984.75, f=21.93)
TABLE6_RESIDUAL = dict(ss=6689.83, df=21, ms=318.56)
TABLE6_LOF = dict(ss=5460.42, df=9, ms=606.71, f=5.92, p="0.0029")
TABLE6_PE = dict(ss=1229.4, df=12, ms=102.45)
TABLE6_TOTAL_DF = 38

# Seed 003 Table 2, column D_v (row 17 only survived as this number)
TABLE2_DV = [34.69, 28, 67.71, 56.06, 22.11, 64.9, 67.49, 70.13, 70.46, 62.5, 63.55, 44.91,
             77.29, 53.13, 46.41, 80, 62.15]

# Seed 003 Table 3 p-values, terms in the order X1, X2, X3, X1X2, X1X3, X2X3, X1^2, X2^2, X3^2, lack of fit
TABLE3 = {
    "Y1": ["0.001", "<0.0001", "<0.0001", "0.0153", "0.0153", "0.5438", "0.0062", "0.0314", "0.0052", "0.5927"],
    "Y2": ["<0.0001", "<0.0001", "0.0006", "0.0008", "0.1369", "0.0348", "<0.0001", "0.0122", "0.0004", "0.4046"],
    "Y3": ["0.0002", "<0.0001", "0.0171", "0.0132", "0.064", "0.064", "0.0019", "0.7452", "0.1863", "0.8395"],
}
TABLE3_TERMS = ["A", "B", "C", "AB", "AC", "BC", "A^2", "B^2", "C^2"]

# Seed 003 optimum (Results): thickness 0.29 mm, height 74.3 mm, 10 teeth
OPT_POINT = (0.29, 74.3, 10.0)
OPT_PRINTED = dict(Y1=11.86, Y2=0.97, Y3=91.13, Dv=78.88)

CODED3 = [Factor("X1", -1, 1), Factor("X2", -1, 1), Factor("X3", -1, 1)]


def p_matches(ours: float, printed: str) -> bool:
    """A p-value agrees with a printed one at the printed precision."""
    if printed.startswith("<"):
        return ours < float(printed[1:])
    decimals = len(printed.split(".")[1])
    return abs(ours - float(printed)) <= 0.5 * 10 ** -decimals + 1e-12


def printed_tol(printed: float | str) -> float:
    """Half a unit of the last printed digit."""
    s = str(printed)
    decimals = len(s.split(".")[1]) if "." in s else 0
    return 0.5 * 10 ** -decimals + 1e-9


@pytest.fixture(scope="module")
def table5():
    return seed001_table5()


@pytest.fixture(scope="module")
def fit001(table5):
    return fit_response_surface(table5, "resistance", SEED001_FACTORS, ["shape"])


@pytest.fixture(scope="module")
def table2():
    return seed003_table2()


@pytest.fixture(scope="module")
def fits003(table2):
    return {y: fit_response_surface(table2, y, CODED3) for y in ("Y1", "Y2", "Y3")}


@pytest.fixture(scope="module")
def score003(table2):
    return comprehensive_score(table2, {"Y1": "min", "Y2": "min", "Y3": "max"}, {"Y1": 0.4, "Y2": 0.4, "Y3": 0.2})


# ----------------------------------------------------------------- designs


def test_seed001_design_is_the_three_level_factorial_by_shape(table5):
    shapes = CategoricalFactor("shape", ("Double incisions", "Four incisions", "Conical"))
    design = three_level_factorial(SEED001_FACTORS, center=5, categorical=[shapes])
    assert design.runs == 39
    ours = Counter(map(tuple, design.natural_table()[["depth", "speed", "shape"]].itertuples(index=False)))
    paper = Counter(map(tuple, table5[["depth", "speed", "shape"]].itertuples(index=False)))
    assert ours == paper


def test_seed003_design_is_box_behnken_and_row17_is_the_missing_point():
    design = box_behnken(SEED003_FACTORS, center=5)
    assert design.runs == 17
    printed16 = seed003_table2(with_row17=False)[["X1", "X2", "X3"]]
    bbd = Counter(map(tuple, design.coded))
    missing = bbd - Counter(map(tuple, printed16.to_numpy()))
    assert missing == Counter({(1.0, 0.0, 1.0): 1})
    nat = design.natural_table()
    assert sorted(set(nat["thickness"].round(6))) == [0.2, 0.3, 0.4]       # Table 1
    assert sorted(set(nat["height"].round(6))) == [65.0, 70.0, 75.0]
    assert sorted(set(nat["number"].round(6))) == [8.0, 10.0, 12.0]


def test_central_composite_axial_distance_closed_forms():
    fs = [Factor("a", 0, 10), Factor("b", 0, 10), Factor("c", 0, 10)]
    rot = central_composite(fs, center=(0, 6), alpha="rotatable", face="ccc")
    assert rot.runs == 8 + 6 + 6
    assert np.abs(rot.coded).max() == pytest.approx((2 ** 3) ** 0.25)
    face = central_composite(fs[:2], center=(0, 5), face="ccf")
    assert face.runs == 4 + 4 + 5 and np.abs(face.coded).max() == 1.0
    assert face.natural_table()["a"].min() == 0.0


def test_randomised_order_is_a_permutation_repeatable_by_seed():
    d = box_behnken(SEED003_FACTORS, center=5)
    r1, r2, r3 = randomised(d, seed=7), randomised(d, seed=7), randomised(d, seed=8)
    assert np.array_equal(r1.coded, r2.coded) and not np.array_equal(r1.coded, r3.coded)
    assert Counter(map(tuple, r1.coded)) == Counter(map(tuple, d.coded))


def test_factor_coding_table1():
    t, h, n = SEED003_FACTORS
    assert t.to_coded([0.2, 0.3, 0.4]).tolist() == pytest.approx([-1, 0, 1])
    assert h.to_coded(74.3) == pytest.approx(0.86)
    assert n.to_natural(0.0) == 10.0
    with pytest.raises(InputError):
        Factor("bad", 1.0, 1.0)


# ----------------------------------------------------------------- seed 001 Table 6


def test_table6_degrees_of_freedom_exact(fit001):
    t = fit001.anova("hierarchical")
    for code, (_, df, _, _) in TABLE6.items():
        assert t.row(code).df == df, code
    assert t.model.df == TABLE6_MODEL["df"] and t.residual.df == TABLE6_RESIDUAL["df"]
    assert t.lack_of_fit.df == TABLE6_LOF["df"] and t.pure_error.df == TABLE6_PE["df"]
    assert t.total.df == TABLE6_TOTAL_DF


def test_table6_hierarchical_sums_of_squares_match_design_expert(fit001):
    """Type II (hierarchical) reproduces every row's sum of squares within 1.1 % (B^2 is the
    worst, -1.03 %), F within 1.3 %, p within 0.003, every significance call, the residual
    within 0.01 %; the p-values of AC and BC and the lack-of-fit test at the printed precision."""
    t = fit001.anova("hierarchical")
    for code, (ss, _, f, p) in TABLE6.items():
        r = t.row(code)
        assert abs(r.ss - ss) / ss < 0.011, (code, r.ss, ss)
        assert abs(r.f - f) / f < 0.013, (code, r.f, f)
        if p.startswith("<"):
            assert r.p < 1e-4
        else:
            assert abs(r.p - float(p)) < 0.003, (code, r.p, p)
            assert (r.p < 0.05) == (float(p) < 0.05)
    assert abs(t.residual.ss - TABLE6_RESIDUAL["ss"]) / TABLE6_RESIDUAL["ss"] < 1e-4
    assert f"{t.model.ss:.2e}" == "1.19e+05"                       # printed 1.19 x 10^5
    # printed total 1.25 x 10^5: Table 5 gives 125,509 (1.26 x 10^5); the table's own model +
    # residual, 17 x 6984.75 + 6689.83 = 125,431, gives the printed 1.25 x 10^5 (see below)
    assert f"{t.total.ss:.2e}" == "1.26e+05"
    assert f"{t.model.ss + t.residual.ss:.2e}" == "1.26e+05"  # ours add up; the paper's do not
    assert t.model.p < 1e-4
    # lack of fit at the printed precision
    assert round(t.lack_of_fit.f, 2) == TABLE6_LOF["f"]
    assert p_matches(t.lack_of_fit.p, TABLE6_LOF["p"])
    assert round(t.pure_error.ms, 2) == TABLE6_PE["ms"]
    assert p_matches(t.row("AC").p, "0.0027") and p_matches(t.row("BC").p, "0.3819")
    at_printed_f = {code for code, (_, _, f, _) in TABLE6.items() if abs(t.row(code).f - f) <= printed_tol(f)}
    assert at_printed_f == {"C", "AB", "BC", "ABC"}


def test_table6_other_ss_types_do_not_match(fit001):
    """The rows that tell the types apart: C (partial gives 4008, paper 14145.9) and A^2
    (sequential gives 4360, paper 2718.67)."""
    h, seq, part = (fit001.anova(k) for k in ("hierarchical", "sequential", "partial"))
    paper_c, paper_a2 = TABLE6["C"][0], TABLE6["A^2"][0]
    assert abs(h.row("C").ss - paper_c) / paper_c < 0.002
    assert abs(part.row("C").ss - paper_c) / paper_c > 0.7
    assert abs(h.row("A^2").ss - paper_a2) / paper_a2 < 0.006
    assert abs(seq.row("A^2").ss - paper_a2) / paper_a2 > 0.5
    assert abs(seq.row("A^2C").ss - TABLE6["A^2C"][0]) / TABLE6["A^2C"][0] > 0.4
    assert "Type II" in h.ss_type and "Type III" in part.ss_type and "Type I)" in seq.ss_type


def test_table6_remaining_differences_are_in_the_data(table5, fit001):
    """Documented disagreement: model-free quantities show the data Design-Expert analysed were
    not exactly Table 5. Pure error (replicated centre points) agrees within the printed 0.1;
    the total sum of squares of Table 5 is 125,509.1 but Table 6 implies 17 x 6984.75 + 6689.83
    = 125,430.6, 78.5 apart: 3.8 times the spread that rounding Table 5 to 0.1 N would cause."""
    y = table5["resistance"].to_numpy()
    sst = float(((y - y.mean()) ** 2).sum())                       # closed form, no model
    groups = table5.groupby(["depth", "speed", "shape"])["resistance"]
    pure = float(((table5["resistance"] - groups.transform("mean")) ** 2).sum())
    t = fit001.anova("hierarchical")
    assert t.total.ss == pytest.approx(sst, rel=1e-12)
    assert t.pure_error.ss == pytest.approx(pure, rel=1e-12)
    assert abs(pure - TABLE6_PE["ss"]) < 0.1
    implied_total = TABLE6_MODEL["df"] * TABLE6_MODEL["ms"] + TABLE6_RESIDUAL["ss"]
    sigma_rounding = math.sqrt(4 * sst * 0.05 ** 2 / 3)           # values uniform within +-0.05 N
    assert abs(sst - implied_total) > 3 * sigma_rounding
    assert round(sst - implied_total, 1) == 78.5


def test_fit_statistics_against_independent_computations(table5, fit001):
    X = np.asarray(fit001.result.model.exog)
    y = table5["resistance"].to_numpy()
    beta, *_ = np.linalg.lstsq(X, y, rcond=None)
    fitted = X @ beta
    sse = float(((y - fitted) ** 2).sum())
    sst = float(((y - y.mean()) ** 2).sum())
    n, p = X.shape
    assert fit001.r2 == pytest.approx(1 - sse / sst)
    assert fit001.adj_r2 == pytest.approx(1 - (sse / (n - p)) / (sst / (n - 1)))
    press = 0.0                                                      # leave-one-out refits
    for i in range(n):
        keep = np.arange(n) != i
        b, *_ = np.linalg.lstsq(X[keep], y[keep], rcond=None)
        press += float((y[i] - X[i] @ b) ** 2)
    assert fit001.press == pytest.approx(press, rel=1e-9)
    assert fit001.pred_r2 == pytest.approx(1 - press / sst, rel=1e-9)
    adeq = (fitted.max() - fitted.min()) / math.sqrt(p * sse / (n - p) / n)
    assert fit001.adeq_precision == pytest.approx(adeq, rel=1e-9)


def test_partial_and_sequential_sums_agree_with_statsmodels_anova_lm(table5, fit001):
    """Partial (Type III) on the same effect-coded, coded-unit model equals statsmodels' typ=3,
    and hierarchical (Type II) of an interaction model its typ=2 (an independent implementation;
    without squares the two containment rules coincide)."""
    res = fit001.result
    sm3 = anova_lm(res, typ=3)
    ours = fit001.anova("partial")
    for r in ours.terms:
        name = [k for k in sm3.index if _sm_term_code(k) == r.code]
        assert len(name) == 1
        assert r.ss == pytest.approx(sm3.loc[name[0], "sum_sq"], rel=1e-8)
    # an interaction model with a categorical factor: Type II containment is the same in both
    data = table5.assign(d=SEED001_FACTORS[0].to_coded(table5.depth), s=SEED001_FACTORS[1].to_coded(table5.speed))
    import statsmodels.formula.api as smf
    sm = smf.ols("resistance ~ d + s + C(shape, Sum) + d:s + d:C(shape, Sum) + s:C(shape, Sum)", data).fit()
    sm2 = anova_lm(sm, typ=2)
    fit = fit_response_surface(table5, "resistance", SEED001_FACTORS, ["shape"], model="interaction")
    expect = {"A": "d", "B": "s", "C": "C(shape, Sum)", "AB": "d:s", "AC": "d:C(shape, Sum)", "BC": "s:C(shape, Sum)"}
    h = fit.anova("hierarchical")
    for code, key in expect.items():
        assert h.row(code).ss == pytest.approx(sm2.loc[key, "sum_sq"], rel=1e-8)


def _sm_term_code(name: str) -> str:
    code = ""
    for piece in name.split(":"):
        if piece.startswith("I(x"):
            code += "AB"[int(piece[3])] + "^2"
        elif piece.startswith("x"):
            code += "AB"[int(piece[1])]
        elif piece.startswith("C(c0"):
            code += "C"
        else:
            return name
    return code


def test_fast_predictor_equals_statsmodels_predict(fit001):
    rng = np.random.default_rng(3)
    x = rng.uniform(-1, 1, (9, 2))
    for lvl in fit001.categorical[0].levels:
        frame = pd.DataFrame({"depth": SEED001_FACTORS[0].to_natural(x[:, 0]),
                              "speed": SEED001_FACTORS[1].to_natural(x[:, 1]), "shape": [lvl] * 9})
        assert np.allclose(fit001.predictor(level=lvl)(x), fit001.predict(frame))   # statsmodels predict


def test_seed001_double_incisions_has_the_least_resistance(fit001, table5):
    """Paper §3.3.2: the double-incision duckbill has the smallest planting resistance. True of
    the fitted minimum and of the shape means of Table 5 (316.8 N against 351.8 and 361.0 N),
    but not at every setting: at 80 mm and 400 mm/s the conical one is lower (353.6 < 416.5 N),
    at 80 mm and 500 mm/s the four-incision one (423.3 < 453.8 N)."""
    best = optimise_surface(fit001, goal="min")
    assert best.level == ("Double incisions",)
    assert table5.groupby("shape")["resistance"].mean().idxmin() == "Double incisions"
    means = table5.groupby(["depth", "speed", "shape"])["resistance"].mean().unstack()
    lowest = means.idxmin(axis=1)
    exceptions = {k: v for k, v in lowest.items() if v != "Double incisions"}
    assert exceptions == {(80.0, 400.0): "Conical", (80.0, 500.0): "Four incisions"}


# ----------------------------------------------------------------- seed 003 Table 2, eq. (4), Table 3


def test_table2_scores_from_eqs_5_to_8(table2, score003):
    ours = score003(table2)
    for k, (o, p) in enumerate(zip(ours, TABLE2_DV)):
        assert abs(o - p) <= printed_tol(p) + 0.005, (k + 1, o, p)
    # the bounds of the normalisations are Table 2's extremes
    bounds = {c.name: (c.low, c.high) for c in score003.criteria}
    assert bounds == {"Y1": (10, 25), "Y2": (0.85, 1.61), "Y3": (84, 98)}


def test_row17_reconstructed_from_eq4_and_confirmed(table2, score003):
    """Row 17 is solved from the printed X1 coefficient of each model, confirmed by the X3
    coefficient, and its score reproduces the surviving 62.15."""
    data = seed003_table2(with_row17=False)
    data = pd.concat([data, pd.DataFrame([dict(X1=1.0, X2=0.0, X3=1.0, Y1=np.nan, Y2=np.nan, Y3=np.nan)], index=[17])])
    solved = {}
    for y, decimals in (("Y1", 0), ("Y2", 2), ("Y3", 0)):
        by_x1 = solve_missing_response(data, y, CODED3, 16, "A", SEED003_EQ4[y]["A"])
        by_x3 = solve_missing_response(data, y, CODED3, 16, "C", SEED003_EQ4[y]["C"])
        step = 10.0 ** -decimals
        assert abs(by_x1 - by_x3) < step, (y, by_x1, by_x3)
        solved[y] = round(by_x1, decimals)
    assert solved == {"Y1": 13.0, "Y2": 1.20, "Y3": 90.0}
    # Y1 has a third check: its printed X1X3 coefficient
    assert solve_missing_response(data, "Y1", CODED3, 16, "AC", SEED003_EQ4["Y1"]["AC"]) == pytest.approx(13.0)
    row = pd.DataFrame([solved])
    assert abs(score003(row)[0] - SEED003_ROW17_SCORE) <= printed_tol(SEED003_ROW17_SCORE)


def test_table3_p_values_reproduce_with_row17(fits003):
    for y, printed in TABLE3.items():
        t = fits003[y].anova("hierarchical")
        for code, p in zip(TABLE3_TERMS, printed[:-1]):
            assert p_matches(t.row(code).p, p), (y, code, t.row(code).p, p)
        assert p_matches(t.lack_of_fit.p, printed[-1]), (y, "lack of fit", t.lack_of_fit.p)
        assert t.model.p < 1e-4                                        # "<0.0001**"
        assert t.lack_of_fit.df == 3 and t.pure_error.df == 4


def test_table3_needs_row17(table2):
    """Without row 17 (16 runs) the p-values of Table 3 do not come out: X1X3 of Y1 is 0.0153
    printed but differs once the run is dropped."""
    fit16 = fit_response_surface(seed003_table2(with_row17=False), "Y1", CODED3)
    assert not p_matches(fit16.anova().row("AC").p, TABLE3["Y1"][4])


def test_eq4_is_the_full_model_with_insignificant_terms_struck(table2, fits003):
    """Eq. (4) keeps exactly the terms with p < 0.05 and prints their full-model coefficients
    (at the printed precision); it is not a refit of the reduced model."""
    for y, printed in SEED003_EQ4.items():
        fit = fits003[y]
        kept = set(significant_terms(fit, 0.05))
        assert kept == {k for k in printed if k != "1"}, y
        assert abs(fit.coefficients["Intercept"] - printed["1"]) <= printed_tol(printed["1"])
        for code, value in printed.items():
            if code != "1":
                assert abs(fit.coefficients[code] - value) <= printed_tol(value), (y, code)
    refit = reduce_model(table2, fits003["Y3"], alpha=0.05)
    assert set(refit.removed) == {"AC", "BC", "B^2", "C^2"}                      # the struck terms
    assert abs(refit.coefficients["Intercept"] - SEED003_EQ4["Y3"]["1"]) > 0.3   # 94.44 vs 94.8


def test_optimum_printed_does_not_follow_from_eq4(score003):
    """Documented disagreement. At (0.29 mm, 74.3 mm, 10) eq. (4) gives Y1 = 12.11 (printed 11.86),
    Y2 = 0.975 (0.97), Y3 = 91.48 (91.13), score 78.45 (78.88)."""
    x = np.array([[f.to_coded(v) for f, v in zip(SEED003_FACTORS, OPT_POINT)]])
    models = {y: CodedPolynomial.from_codes(c, 3) for y, c in SEED003_EQ4.items()}
    pred = {y: float(models[y](x)[0]) for y in models}
    # closed form of eq. (4) at X = (-0.1, 0.86, 0)
    x1, x2 = -0.1, 0.86
    y1 = 15.2 - 1.5 * x1 - 4.5 * x2 + 1.25 * x1 * x2 - 1.48 * x1 ** 2 + 1.02 * x2 ** 2
    assert pred["Y1"] == pytest.approx(y1)
    assert abs(pred["Y1"] - OPT_PRINTED["Y1"]) > 0.2
    assert abs(pred["Y2"] - OPT_PRINTED["Y2"]) < 0.01 and round(pred["Y2"], 2) != OPT_PRINTED["Y2"]
    assert abs(pred["Y3"] - OPT_PRINTED["Y3"]) > 0.3
    s = score003(pd.DataFrame({k: [v] for k, v in pred.items()}))[0]
    assert abs(s - OPT_PRINTED["Dv"]) > 0.3
    # the printed predictions themselves score 78.91 by eqs. (5)-(8): consistent with 78.88
    # within the rounding of Y2 = 0.97 (+-0.005 moves the score by +-0.26)
    s_printed = score003(pd.DataFrame({k: [OPT_PRINTED[k]] for k in ("Y1", "Y2", "Y3")}))[0]
    assert abs(s_printed - OPT_PRINTED["Dv"]) < 0.4 * 0.005 / 0.76 * 100


def test_optimum_of_the_score_lies_elsewhere(score003):
    """The score of eq. (4)'s predictions is larger than the printed 78.88 inside the design
    region: the maximum (whole numbers of teeth) is at the height bound 75 mm; the
    thickness is stationary there (finite differences)."""
    models = {y: CodedPolynomial.from_codes(c, 3) for y, c in SEED003_EQ4.items()}

    def objective(x):
        return score003({y: m(x) for y, m in models.items()})

    opt = optimise(objective, SEED003_FACTORS, discrete={"number": [8, 9, 10, 11, 12]}, seed=0)
    assert opt.value > OPT_PRINTED["Dv"] + 2
    assert opt.natural["height"] == pytest.approx(75.0)
    x = np.array(opt.coded)
    h = 1e-5
    e = np.array([h, 0, 0])
    assert abs((objective(x + e) - objective(x - e))[0] / (2 * h)) < 1e-4
    assert -1 < x[0] < 1


# ----------------------------------------------------------------- scores, desirability


def test_normalisations_closed_form():
    assert normalise_smaller([10, 17.5, 25]).tolist() == [1.0, 0.5, 0.0]
    assert normalise_larger([84, 91, 98]).tolist() == [0.0, 0.5, 1.0]
    assert normalise_smaller([5], low=10, high=25)[0] == pytest.approx(4 / 3)   # not clipped (eq. 5)
    with pytest.raises(InputError):
        normalise_larger([3, 3, 3])


def test_desirability_closed_form():
    assert desirability_smaller([0, 5, 10, 12], 0, 10).tolist() == [1.0, 0.5, 0.0, 0.0]
    assert desirability_larger([5], 0, 10, s=2)[0] == pytest.approx(0.25)
    assert overall_desirability([0.25, 1.0]) == pytest.approx(0.5)
    assert overall_desirability([0.5, 0.25], weights=[2, 1]) == pytest.approx((0.5 ** 2 * 0.25) ** (1 / 3))
    with pytest.raises(InputError):
        comprehensive_score(pd.DataFrame({"a": [1, 2]}), {"a": "min"}, {"a": 0.7})


# ----------------------------------------------------------------- rsm generic


def test_exact_quadratic_recovered_from_a_ccd():
    fs = [Factor("u", 10, 20), Factor("v", 0, 4)]
    d = central_composite(fs, center=(0, 5), alpha="rotatable").natural_table()
    a, b = fs[0].to_coded(d.u), fs[1].to_coded(d.v)
    rng = np.random.default_rng(11)
    d["y"] = 3 + 2 * a - b + 0.5 * a * b - 1.5 * a ** 2 + 0.25 * b ** 2 + rng.normal(0, 0.01, len(d))
    fit = fit_response_surface(d, "y", fs)
    X = np.column_stack([np.ones(len(d)), a, b, a * b, a ** 2, b ** 2])
    beta, *_ = np.linalg.lstsq(X, d.y, rcond=None)
    got = [fit.coefficients[k] for k in ("Intercept", "A", "B", "AB", "A^2", "B^2")]
    assert np.allclose(got, beta, atol=1e-10)
    poly = fit.polynomial()
    assert np.allclose(poly(np.column_stack([a, b])), X @ beta)


def test_reduce_model_keeps_hierarchy(table5):
    fit = fit_response_surface(table5, "resistance", SEED001_FACTORS, ["shape"])
    red = reduce_model(table5, fit, alpha=0.05)
    for t in red.terms:
        for u in fit.terms:
            if t.contains(u):
                assert u in red.terms, (t.code(), u.code())
    assert red.removed and all(code not in red.term_codes() for code in red.removed)


def test_surface_figure_renders(fit001, tmp_path):
    fig = surface_figure(fit001.predictor(level="Double incisions"), fit001.factors, "depth", "speed",
                         title="double incisions", zlabel="resistance (N)", n=11)
    path = tmp_path / "surface.png"
    fig.savefig(path)
    assert path.stat().st_size > 10_000 and len(fig.axes) == 3
    with pytest.raises(InputError):
        surface_figure(fit001.predictor(level="Conical"), fit001.factors, "depth", "depth")


def test_fit_errors_are_input_errors(table5):
    with pytest.raises(InputError, match="no column 'force'"):
        fit_response_surface(table5, "force", SEED001_FACTORS)
    bad = table5.astype({"depth": object}).copy()
    bad.iloc[4, bad.columns.get_loc("depth")] = "deep"
    with pytest.raises(InputError, match="row 5"):
        fit_response_surface(bad, "resistance", ["depth", "speed"])
    with pytest.raises(InputError, match="needs at least"):
        fit_response_surface(table5.iloc[:9], "resistance", ["depth", "speed"], ["shape"])
    two = table5[table5.depth != 70]
    with pytest.raises(InputError, match="cannot separate"):
        fit_response_surface(two, "resistance", ["depth", "speed"])
    fit = fit_response_surface(table5, "resistance", SEED001_FACTORS, ["shape"])
    with pytest.raises(InputError, match="ss_type"):
        fit.anova("type iv")


# ----------------------------------------------------------------- CLI


def _parser():
    from synthesis.cli import build_parser

    return build_parser()


def test_cli_rsm_prints_table6_and_optimum(tmp_path, table5, capsys):
    csv = tmp_path / "table5.csv"
    table5.to_csv(csv)
    args = _parser().parse_args(["rsm", str(csv), "--response", "resistance", "--factors", "depth", "speed",
                                 "--categorical", "shape", "--goal", "min"])
    from synthesis.cli import _cmd_rsm

    assert args.func is _cmd_rsm
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "hierarchical (Type II)" in out
    def line(start):
        return next(l for l in out.splitlines() if l.startswith(start))

    assert "0.0027" in line("AC depth*shape")                      # Table 6 p of AC
    assert "0.3819" in line("BC speed*shape")                      # Table 6 p of BC
    lof = line("Lack of fit").split()
    assert lof[4] == "9" and lof[6] == "5.92" and lof[7] == "0.0029"   # Table 6 lack of fit
    assert line("Pure error").split()[3] == "12" and line("Residual").split()[2] == "21"
    assert "shape = Double incisions" in out                        # paper: double incisions is least


@pytest.mark.parametrize("content, args, match", [
    ("depth,speed,resistance\n60,300,200\n", ["--factors", "depth", "speed", "--categorical", "shape"], "no column 'shape'"),
    ("depth,speed,resistance\n60,300,200\n70,x,210\n", ["--factors", "depth", "speed"], "line 3"),
    ("depth,speed,resistance\n60,300,200\n70,400,210\n80,500,260\n60,500,230\n", ["--factors", "depth", "speed"], "needs at least"),
    ("", ["--factors", "depth"], "empty"),
])
def test_cli_rsm_bad_csv(tmp_path, content, args, match):
    csv = tmp_path / "bad.csv"
    csv.write_text(content)
    ns = _parser().parse_args(["rsm", str(csv), "--response", "resistance", *args])
    with pytest.raises(InputError, match=match) as info:
        command.run(ns)
    assert "\n" not in str(info.value)


def test_cli_rsm_missing_file(tmp_path):
    ns = _parser().parse_args(["rsm", str(tmp_path / "none.csv"), "--response", "y", "--factors", "a"])
    with pytest.raises(InputError, match="no such file"):
        command.run(ns)
