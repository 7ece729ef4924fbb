<?xml version="1.0" encoding="UTF-8"?>
<!-- bad_input skipped (its mount cases), which tests/skips/allowed_skips.txt allows. -->
<testsuite name="(empty)"
	tests="2"
	failures="0"
	disabled="0"
	skipped="1"
	hostname=""
	time="0"
	>
	<testcase name="test_io" classname="test_io" time="0.256787" status="run">
		<system-out>All tests passed</system-out>
	</testcase>
	<testcase name="bad_input" classname="bad_input" time="52.1" status="notrun">
		<skipped message="SKIP_RETURN_CODE=77"/>
		<system-out>run_cases: mounting a tmpfs is not permitted (not root, no CAP_SYS_ADMIN): the full-disk cases will be SKIPPED</system-out>
	</testcase>
</testsuite>
