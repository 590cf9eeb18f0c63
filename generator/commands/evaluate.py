"""``faultgen evaluate --model MODEL.pt --cwru DIR [--channel DE|FE] [--json FILE] [--plot FILE.png]``."""

from __future__ import annotations

import argparse

HELP = "evaluate a trained model on real CWRU records (window and record accuracy, confusion matrix)"


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", required=True, metavar="MODEL.pt", help="model file written by `faultgen train`")
    p.add_argument("--cwru", metavar="DIR", default=None,
                   help="folder of CWRU records, .mat and/or .npz, any subset (default: $FAULTGEN_CWRU_DIR, "
                        "else ../shared/cwru)")
    p.add_argument("--channel", default="DE", help="accelerometer: DE (drive end, default), FE (fan end) or BA")
    p.add_argument("--records", nargs="+", type=int, metavar="N", default=None,
                   help="only these CWRU record numbers")
    p.add_argument("--stride", type=int, default=None, help="samples between windows (default: the model's window)")
    p.add_argument("--json", metavar="FILE", help="write the metrics as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="draw the confusion matrix")


def run(args: argparse.Namespace) -> int:
    from ..errors import ConfigError
    from ..ml.cwru import check_channel, default_dir

    channel = check_channel(args.channel)
    directory = args.cwru or default_dir()
    if args.stride is not None and args.stride < 1:
        raise ConfigError(f"--stride {args.stride}: must be at least 1")
    from ..ml.evaluate import confusion_figure, evaluate_cwru, format_report, write_json

    result = evaluate_cwru(args.model, directory, channel=channel, stride=args.stride, records=args.records)
    print(format_report(result, title=f"{args.model} on CWRU records in {directory} (channel {channel})"))
    if args.json:
        write_json(result, args.json)
    if args.plot:
        from ..plots import save_figure

        save_figure(confusion_figure(result), args.plot)
    return 0
