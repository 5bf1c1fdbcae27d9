"""ROS domain ids of the tests (no rclpy import: safe for any test module)."""

from __future__ import annotations

import os


def ros_domain(domain_id: int) -> int:
    """The ROS_DOMAIN_ID a test's nominal domain maps to on this run.

    Tests name fixed domains (one range per file) so that files never hear each other;
    ``HPCFOUL_TEST_DOMAIN_OFFSET`` shifts every one of them, so that two suites running on
    one machine at once (two clones, two developers) do not hear each other either.
    """
    offset = int(os.environ.get('HPCFOUL_TEST_DOMAIN_OFFSET', '0'))
    domain = domain_id + offset
    if not 0 <= domain <= 232:
        raise ValueError(f'HPCFOUL_TEST_DOMAIN_OFFSET={offset} puts domain {domain_id} at '
                         f'{domain}, outside the valid ROS_DOMAIN_ID range 0-232')
    return domain
