"""The `sensvla` console script of the Python package: the commands that live
in Python (export-lerobot). Errors follow the C++ CLI: one line on stderr,
exit 2 for bad input, 1 for an internal failure."""
import argparse
import sys


def main(argv=None):
    parser = argparse.ArgumentParser(prog="sensvla", description="sensVLA Python commands")
    sub = parser.add_subparsers(dest="command", required=True)
    export = sub.add_parser("export-lerobot", help="Write recordings as a LeRobot v3 dataset")
    export.add_argument("--data", required=True, help="dataset directory (one .mcap per sequence)")
    export.add_argument("--out", required=True, help="new or empty output directory")
    export.add_argument("--splits", default="train,val", help="comma-separated splits to export")
    export.add_argument("--fps", type=int, default=25, help="frame rate (the control rate)")
    export.add_argument("--vcodec", default="h264", help="video codec (h264, libsvtav1, ...)")
    args = parser.parse_args(argv)
    try:
        from .data import export_lerobot

        info = export_lerobot(args.data, args.out, splits=tuple(args.splits.split(",")), fps=args.fps,
                              vcodec=args.vcodec)
    except ValueError as e:
        print(f"sensvla: error: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:
        print(f"sensvla: error: {e}", file=sys.stderr)
        return 1
    print(f"wrote {info['total_episodes']} episodes, {info['total_frames']} frames to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
