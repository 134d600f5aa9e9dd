"""A live solve log read while its node writes (the flaky log_dir race): a reader that
tails the current file (no summary yet, the provisional end) finds every solve committed before
it opened the file, whatever the moment, and never fails on the file's last commit being
overwritten under it."""

import threading

from loadopt_ros.solve_log import SolveLog, read_solve_log

from test_solve_log import PARAMS, log_solves


def test_a_tailing_reader_finds_every_committed_solve(tmp_path):
    log = SolveLog(tmp_path, node_name="loadopt_node", fsync=False)
    assert log.log_model("m0", "<robot name='r'/>", PARAMS)
    committed = [0]
    done = threading.Event()

    def writer():
        for i in range(200):
            log_solves(log, 1, offset=i)
            committed[0] = i + 1
        done.set()

    t = threading.Thread(target=writer)
    t.start()
    reads, short = 0, []
    while not done.is_set() or reads < 5:
        before = committed[0]
        contents = read_solve_log(log.path)
        after = committed[0]
        n = len(contents.solves)
        if not before <= n <= after + 1:  # +1: a commit completes while the file is read
            short.append((before, n, after, contents.problems[:2]))
        reads += 1
    t.join()
    log.close()
    print(f"{reads} reads of the live file while 200 solves were committed")
    assert not short, short[:5]
    assert len(read_solve_log(log.path).solves) == 200
