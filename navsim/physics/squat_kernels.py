"""Taichi ``ti.func``s of the squat by cross-section and the shallow-water resistance (restated from
:mod:`navsim.physics.confined`, whose float64 functions are their reference): one vessel per thread."""

from functools import cache
from types import SimpleNamespace

from navsim.physics import confined as CW  # noqa: N812
from navsim.physics import squat as SQ  # noqa: N812
from navsim.physics.params import P
from navsim.physics.samplers import field_samplers
from navsim.runtime import ti


@cache
def squat_funcs(real_name: str = "float32", squat: bool = True) -> SimpleNamespace:
    """Build (once per process, dtype and squat switch) the squat and resistance ``ti.func``s for ``real`` =
    f32/f64; with ``squat`` off the section is the placeholder (phi 0, type and blockage -1)."""
    real = {"float32": ti.f32, "float64": ti.f64}[real_name]
    vec8 = ti.types.vector(8, real)
    sample_depth = field_samplers(real_name).sample_depth
    n_strips = SQ.SQUAT_SECTION_NODES
    G = CW.GRAVITY

    @ti.func
    def section(s, p: ti.template(), dgrid: ti.template(), dmeta: ti.template(), did: ti.i32):
        """The section through midship perpendicular to the heading (squat.squat_section): phi = h_T/h (1: canal),
        the Schijf critical speed of the wet section (m/s), the PIANC type, the blockage, and 1 when the blockage
        was limited."""
        phi = ti.cast(0.0, real)
        v_canal = ti.cast(1.0, real)
        kind = ti.cast(-1.0, real)
        blockage = ti.cast(-1.0, real)
        limited = 0
        if ti.static(squat):
            sn = ti.sin(s[2])
            cs = ti.cos(s[2])
            h = ti.max(sample_depth(dgrid, dmeta, did, s[0], s[1]), 1e-3)
            dy = 0.5 * p[P["influence_width"]] / n_strips
            area = ti.cast(0.0, real)
            width = ti.cast(0.0, real)
            lowest = h
            land = 0
            for side in ti.static(range(2)):
                sgn = 1.0 - 2.0 * side  # starboard, then port
                wet = 1
                for k in range(n_strips):  # a serial loop: the kernel stays small
                    off = sgn * (k + 0.5) * dy
                    d = sample_depth(dgrid, dmeta, did, s[0] + off * cs, s[1] - off * sn)
                    if wet == 1 and d <= 0.0:  # the first dry strip ends the side: water behind land does not count
                        wet = 0
                        land = 1
                    if wet == 1:
                        area += d * dy
                        width += dy
                        lowest = ti.min(lowest, d)
            area = ti.max(area, 1e-9)
            width = ti.max(width, dy)
            phi = ti.min(ti.max((h - lowest) / h, 0.0), 1.0)
            blockage = p[P["midship_area"]] / area
            if blockage > SQ.SQUAT_MAX_BLOCKAGE:
                blockage = SQ.SQUAT_MAX_BLOCKAGE
                limited = 1
            v_canal = ti.pow(2.0 * ti.sin(ti.asin(1.0 - blockage) / 3.0), 1.5) * ti.sqrt(G * area / width)
            kind = ti.cast(SQ.SECTION_UNRESTRICTED, real)
            if phi >= SQ.TRENCH_MIN_STEP:
                kind = ti.cast(SQ.SECTION_TRENCH, real)
            if land == 1:
                phi = 1.0
                kind = ti.cast(SQ.SECTION_CANAL, real)
        return phi, v_canal, kind, blockage, limited

    @ti.func
    def step_terms(p: ti.template(), depth: real, phi: real, v_canal: real):
        """What the squat and the resistance take from the step's depth (m) and section, once per RK4 step: Römisch's
        critical speed of the section (m/s), his stern-sinkage scale (m), the speed (m/s) above which Fnh is limited;
        Lackenby's depth (m) and area loss, the FHR depth factor, the resistance factor without Lackenby's wave term
        and the U^2 (m^2/s^2) above which that term is not zero (squat.romisch_squat_m,
        confined.shallow_resistance_factor)."""
        T = p[P["draft"]]
        hs = ti.max(depth, p[P["squat_floor_m"]])
        ht = hs / T
        root_gh = ti.sqrt(G * hs)
        x_open = ht * p[P["lpp_beam"]]
        power = ti.cast(0.0, real)
        if ti.static(SQ.ROMISCH_VCR_EXPONENT == 0.125):  # three square roots cost less than a pow
            power = ti.sqrt(ti.sqrt(ti.sqrt(x_open)))
        else:
            power = ti.pow(x_open, SQ.ROMISCH_VCR_EXPONENT)
        v_open = SQ.ROMISCH_VCR_UNRESTRICTED * power * root_gh
        v_critical = (1.0 - phi) * v_open + phi * v_canal
        stern_scale = SQ.ROMISCH_CV * SQ.ROMISCH_KDT * ti.sqrt(ht) * T
        hl = ti.max(hs, p[P["lackenby_limit_m"]])
        area_loss = CW.LACKENBY_AREA_COEFFICIENT * ti.max(p[P["midship_area"]] / (hl * hl) - CW.LACKENBY_AREA_OFFSET,
                                                          0.0)
        ratio = CW.FHR_REFERENCE_DEPTH_TO_DRAFT * T / hs
        deep = ti.cast(1.0, real)
        if ratio > 1.0:
            deep = ti.pow(ratio, CW.FHR_RESISTANCE_EXPONENT)
        still = ti.min(ti.max(area_loss, 0.0), 0.9)
        return vec8(v_critical, stern_scale, CW.SQUAT_MAX_DEPTH_FROUDE * root_gh, hl, area_loss, deep,
                    deep / ((1.0 - still) * (1.0 - still)), G * hl / CW.LACKENBY_TANH_CUTOFF)

    @ti.func
    def sinkage(p: ti.template(), U: real, t):
        """Römisch (1989) bow and stern sinkage (m) at through-water speed U (squat.romisch_squat_m) for the step's
        terms ``t`` (step_terms), and 1 when Fnh or V / V_cr was limited."""
        ratio = U / t[0]
        limited = 0
        if ratio > SQ.ROMISCH_MAX_SPEED_RATIO or U > t[2]:
            limited = 1
        ratio = ti.min(ratio, SQ.ROMISCH_MAX_SPEED_RATIO)
        e = ratio - 0.5
        stern = t[1] * ratio * ratio * (e * e * e * e + SQ.ROMISCH_CV_OFFSET)
        return p[P["romisch_cf"]] * stern, stern, limited

    @ti.func
    def resistance_factor(U: real, t) -> real:
        """The hull-resistance multiplier (confined.shallow_resistance_factor) at through-water speed U for the
        step's terms ``t`` (step_terms): Lackenby within its range, the FHR depth law below h/T 1.8."""
        factor = t[6]
        if U * U > t[7]:  # Lackenby's wave term (x = g h / U^2 below its cutoff)
            wave = 1.0 - ti.sqrt(ti.tanh(G * t[3] / (U * U)))
            loss = ti.min(ti.max(t[4] + wave, 0.0), 0.9)
            factor = t[5] / ((1.0 - loss) * (1.0 - loss))
        return factor

    return SimpleNamespace(vec8=vec8, section=section, step_terms=step_terms, sinkage=sinkage,
                           resistance_factor=resistance_factor)
