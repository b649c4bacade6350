"""The ``eval stats-e2e`` switches of the recorded-stats corrections (each on by default, each with its --no-...)."""

# (switch, help): each sets ``args.no_...``; the corrections run in the order docs/analytics.md gives
CORRECTION_SWITCHES = (
    ("--no-retro", "do not carry an identity change (an undone id swap, two- or n-way) back to the crossing where it "
                   "began (perception.identity.retro; on by default: the recorded stats are corrected)"),
    ("--no-earlier-holders", "carry an identity change back only to a crossing with the track that held the identity "
                             "last (by default, where that track never met the track or held it under 1 s, a track it "
                             "held earlier in the window is tried, unless the change lasts only because the recording "
                             "ends: retro.earlier_holders / brief_s / earlier_at_end; "
                             "docs/bench/history/analytics-e2e.md)"),
    ("--no-cold-start", "do not undo the tracker swaps of the game's first 15 s that each identity's later look shows "
                        "(perception.identity.cold_start; on by default, recorded stats only)"),
    ("--no-contact-judge", "do not undo the tracker swaps at any contact of the game that the two identities' "
                           "whole-game look shows (perception.identity.contact_judge; on by default, recorded stats "
                           "only)"),
    ("--no-kit-swaps", "keep the id swaps between the teams that the kit teams show (two identities' kit teams "
                       "flipping opposite ways where they met, each held 8 s; perception.identity.kit_swaps, after "
                       "the contact judge; on by default, recorded stats only: procedural 99, "
                       "docs/bench/history/analytics-e2e.md, \"Session 23 (scrum)\")"),
    ("--no-detours", "keep an identity's short detours onto other players' tracks (perception.identity.detours; on by "
                     "default, recorded stats only)"),
    ("--no-swap-back", "keep the identity layer's short swap-backs (an identity on another player's track for up to "
                       "2 s while its own track missed frames, given back; perception.identity.swap_back; on by "
                       "default, recorded stats only, before the retro-correction)"),
    ("--no-apart", "keep the identity layer's changes between tracks that never came within 5 m of each other in the "
                   "10 s before, seen together at least 1 s of it (perception.identity.apart, apart.together_s; on by "
                   "default, recorded stats only: no tracker swap can move a player between such tracks; "
                   "docs/bench/history/analytics-e2e.md)"),
)


def add_correction_switches(parser) -> None:
    """The recorded-stats corrections' ``--no-...`` switches (``CORRECTION_SWITCHES``)."""
    for flag, text in CORRECTION_SWITCHES:
        parser.add_argument(flag, action="store_true", help=text)


def add_retro_arguments(parser) -> None:
    """The retro-correction's settings that ``eval stats-e2e`` exposes (``retro.passing_s``)."""
    parser.add_argument("--passing-s", type=float, default=None, metavar="S",
                        help="retro.passing_s: an identity that leaves a track for at most S seconds and comes back, "
                             "held at least S before and after, is taken never to have left (a passing change; "
                             "default 5; 3 before session 25; procedural 403's 2.4-s and 603's 4.8-s wrong changes; "
                             "docs/bench/history/analytics-e2e.md, \"Session 25 (passing)\")")
    parser.add_argument("--no-give-holder", action="store_true",
                        help="keep a carried-back change's holder's samples under the new identity (by default, "
                             "retro.give_holder, those since the crossing take the track's old identity where it has "
                             "none in the frame: procedural 97; docs/bench/history/analytics-e2e.md, "
                             "\"Session 24 (passing)\")")


def retro_config(args):  # -> RetroConfig | None
    """The ``RetroConfig`` of the parsed arguments (None: ``--no-retro``); a bad value raises ConfigError."""
    from perception.identity.retro import RetroConfig

    if args.no_retro:
        return None
    given = {} if args.passing_s is None else {"passing_s": args.passing_s}  # not given: the default
    if getattr(args, "no_give_holder", False):
        given["give_holder"] = False
    return RetroConfig(earlier_holders=not args.no_earlier_holders, **given)
