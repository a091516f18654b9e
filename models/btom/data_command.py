"""``ppl-ige data fetch``: the BToM data (Baker et al. 2017) onto this machine.

Examples::

    ppl-ige data fetch                                 # download clbaker/BToM at the pinned commit
    ppl-ige data fetch --from ~/src/BToM               # a local copy of the release (no network)
    ppl-ige data fetch --dest ./btom-data --json       # elsewhere; then --data ./btom-data or $PPL_IGE_DATA
"""

from __future__ import annotations

import sys

from ..common.cli_support import CliError, add_command, print_json


def register(subparsers) -> None:
    data = subparsers.add_parser("data", help="get the data the models read (the BToM release)",
                                 description="Get the data the models read.")
    sub = data.add_subparsers(dest="data_command", metavar="ACTION", parser_class=type(data))
    p = add_command(sub, "fetch", help="download, check and convert the authors' BToM release",
                    description=("Download the authors' BToM release (clbaker/BToM at a pinned commit) as a "
                                 "zip archive, check the SHA-256 of every file used, convert them into the "
                                 "files ppl_ige reads and store them in the user's data directory."),
                    epilog=__doc__.split("Examples::")[1],
                    json_help='print {"dest", "commit", "files"} as one JSON object')
    p.add_argument("--from", dest="source", metavar="DIR",
                   help="a local copy of the release, laid out as the repository (no download)")
    p.add_argument("--dest", metavar="DIR", help="where to store the converted files (default: the user's "
                   "data directory, where ppl-ige looks)")
    p.add_argument("--url", default=None,
                   help="the zip archive's address (default: GitHub's, at the pinned commit)")
    p.set_defaults(func=run)
    data.set_defaults(func=lambda args: _no_action(data))


def _no_action(parser) -> int:
    parser.print_help(sys.stderr)
    raise CliError("data: say what to do, e.g. `ppl-ige data fetch`")


def run(args) -> int:
    from ppl_ige.models.btom.data.fetch import RELEASE_URL, FetchError, fetch_release
    from ppl_ige.models.btom.data.release import RELEASE_COMMIT

    if args.source is not None and args.url is not None:
        raise CliError("give either --from DIR or --url URL, not both")
    show = not args.json and sys.stderr.isatty()
    try:
        dest = fetch_release(args.dest, source=args.source, url=args.url or RELEASE_URL, progress=show)
    except FetchError as e:
        raise CliError(str(e)) from None
    files = sorted(p.name for p in dest.iterdir())
    if args.json:
        print_json({"dest": str(dest), "commit": RELEASE_COMMIT, "files": files})
    else:
        print(f"BToM data ({len(files)} files, clbaker/BToM at {RELEASE_COMMIT[:10]}) written to {dest}")
    return 0
