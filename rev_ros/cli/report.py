"""`rev report`: the parser; the report itself is `rev_ros.evaluation.report`."""


def add_parser(sub):
    """Register `rev report`."""
    p = sub.add_parser('report', help='results.json of rev eval -> Markdown table and figures')
    p.add_argument('--results', nargs='+', required=True, help='rev eval output directories (or results.json files)')
    p.add_argument('--out', default='out/report', help='directory for report.md and the PNG figures')
    p.add_argument('--settings', nargs='*', default=['detour', 'via'],
                   help='settings that get a trajectory overlay figure')
    p.set_defaults(func=run)


def run(args) -> int:
    """Write the report; 2 when a results file is missing."""
    from rev_ros.evaluation.report import write_report
    try:
        done = write_report(args.results, args.out, tuple(args.settings))
    except FileNotFoundError as err:
        print(f'rev report: {err}')
        return 2
    print(done['markdown'])
    print('written: ' + ', '.join(done['files']))
    return 0
