"""isolator.io: job logging (the host line, and other libraries' loggers captured into the job log)."""

from __future__ import annotations

import logging

from isolator.io import job_logger


def test_job_logger_writes_host_line_and_captured_loggers(tmp_path):
    path = tmp_path / "logs" / "job.log"
    log = job_logger(path, "test_io_job", capture=("test_io_other",))
    log.info("own message")
    logging.getLogger("test_io_other").info("captured message")
    logging.getLogger("test_io_unrelated").warning("not in the job log")
    for h in log.handlers:
        h.flush()
    lines = path.read_text(encoding="utf-8").splitlines()
    assert "INFO isolator.test_io_job: running on host" in lines[0]
    assert any(line.endswith("INFO isolator.test_io_job: own message") for line in lines)
    assert any(line.endswith("INFO test_io_other: captured message") for line in lines)
    assert not any("not in the job log" in line for line in lines)
    assert len(lines) == 3
    # a second job logger in the same process takes the captured logger over (no duplicate lines)
    second = tmp_path / "second.log"
    job_logger(second, "test_io_job", capture=("test_io_other",))
    logging.getLogger("test_io_other").info("once")
    assert len(logging.getLogger("test_io_other").handlers) == 1
    assert path.read_text(encoding="utf-8").count("once") == 0
    assert second.read_text(encoding="utf-8").count("once") == 1
