"""``epicycle carrier-fe [CONFIG] --lengths FROM:TO:N --out DIR``: the carrier plate's shift table.

DIR receives ``shift_table.csv`` (the format ``crack.shift_table`` reads, with its load case in
comment lines), ``shift_law.json`` (the cubic fit, Eq. (14)), ``post_stiffness.csv`` (the posts'
tangential stiffnesses, as the compliant-post model uses them), ``sif.csv`` (K_I, K_II at each tip)
and the figures ``mesh.png``, ``deformed.png``, ``stress.png``, ``shift_curves.png``.
"""

from __future__ import annotations

__all__ = ["run_carrier_fe"]


def run_carrier_fe(args, load, grid, print_result, check_out) -> int:
    """The command's body; ``load``, ``grid``, ``print_result``, ``check_out``: the CLI's helpers."""
    from dataclasses import replace

    from epicycle.carrier.analysis import analyse_carrier
    from epicycle.carrier.geometry import carrier_from_config
    from epicycle.errors import ConfigError, check_int
    if args.config_file and args.config:
        raise ConfigError("carrier-fe: give the configuration as CONFIG or --config, not both")
    if args.config_file:
        args.config = args.config_file
    post, args.crack_post = args.crack_post, None         # the plate's crack post, not the dynamic model's
    cfg = load(args)
    plate = carrier_from_config(cfg)
    import sys

    from epicycle.carrier.geometry import borrowed_plate_values
    warnings = list(borrowed_plate_values(cfg))
    for w in warnings:
        print(f"epicycle: warning: {w}", file=sys.stderr)
    changes = {}
    if post is not None:
        changes["crack_post"] = check_int("carrier.crack_post", post, 1, plate.n_posts)
    if args.post_model:
        changes["post_model"] = args.post_model
    if args.analysis:
        changes["analysis"] = args.analysis
        section = cfg.data.get("carrier", {})
        if args.analysis == "solid" and plate.analysis != "solid":    # the solid's own default sizes
            from epicycle.carrier.geometry import SOLID_MESH_SIZE, SOLID_TIP_SIZE
            if "mesh_size_mm" not in section:
                changes["mesh_size"] = SOLID_MESH_SIZE
            if "tip_size_mm" not in section:
                changes["tip_size"] = SOLID_TIP_SIZE
    for attr, name in (("mesh_size", "mesh_size"), ("tip_size", "tip_size")):
        if getattr(args, attr) is not None:
            from epicycle.errors import check_range
            changes[name] = check_range(f"carrier.{name}_mm", getattr(args, attr), 0, 1e4, lo_open=True, unit="mm") * 1e-3
    plate = replace(plate, **changes).validate() if changes else plate
    lengths = grid(args.lengths, "--lengths")
    out = check_out(args.out, "dir", "--out")
    res = analyse_carrier(plate, lengths, workers=args.workers, scheduler=args.scheduler,
                          progress=not args.no_progress, cache_dir=args.cache, use_cache=not args.no_cache)
    files = {k: str(v) for k, v in res.write(out, figures=not args.no_figures).items()}
    summary = dict(res.summary(), files=files, warnings=warnings)
    k = plate.crack_post - 1
    lines = [f"carrier plate {plate.digest()}: {plate.n_posts} posts on {plate.post_circle_radius * 1e3:g} mm, "
             f"{plate.thickness * 1e3:g} mm thick, {plate.post_model} posts, {plate.post_load:g} N per post, "
             f"crack at post {plate.crack_post} ({plate.crack_side} side); " + (
                 "plane stress, P2 triangles" if plate.analysis == "plane-stress" else
                 f"3-D solid, P2 tetrahedra in {plate.layers} layers, load {plate.post_load_height * 1e3:g} mm above "
                 "the mid-plane (no stress intensity factors)"),
             f"{'length [mm]':>11s} " + " ".join(f"{'post ' + str(i + 1):>9s}" for i in range(plate.n_posts))
             + f" {'K_I start':>10s} {'K_I end':>10s} [MPa m^0.5]"]
    for l, s, kk in zip(res.lengths_mm, res.shift_deg, res.sif):
        lines.append(f"{l:11.4g} " + " ".join(f"{v:9.5f}" for v in s) + " "
                     + " ".join(f"{v / 1e6:10.3f}" if v == v else f"{'-':>10s}" for v in kk[:, 0]))
    a1, a2, a3 = res.law.coefficients_deg
    lines.append(f"shift law of post {plate.crack_post} (Eq. 14 form): a1 = {a1:.4g}, a2 = {a2:.4g}, a3 = {a3:.4g} "
                 f"[deg, l in mm]; uncracked shift {res.shift_deg[res._i0, k]:.5f} deg")
    contact = res.contact_warnings()
    if contact:
        what = ("crack faces closed at the tip (frictionless contact; K_I = 0 there)" if res.plate.crack_face_contact
                else "K_I < 0 (faces pressed together; this no-contact analysis overstates the crack's compliance there)")
        lines.append(f"{what} at {len(contact)} tip(s): "
                     + ", ".join(f"{l:g} mm {t}" for l, t in contact))
    lines.append(f"{len(res.lengths_mm)} lengths in {res.seconds:.1f} s ({res.cached} from the cache)")
    lines += [f"wrote {f}" for k, f in files.items() if not k.startswith("field_")]
    lines.append(f"wrote {sum(k.startswith('field_') for k in files)} fields (mesh, displacement, stress) in "
                 f"{out / 'fields'}")
    print_result(summary, args.json, "\n".join(lines))
    return 0
