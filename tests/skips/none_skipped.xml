<?xml version="1.0" encoding="UTF-8"?>
<!-- Two tests, both run. -->
<testsuite name="(empty)" tests="2" failures="0" disabled="0" skipped="0" hostname="" time="0">
	<testcase name="test_io" classname="test_io" time="0.256787" status="run"/>
	<testcase name="test_geometry" classname="test_geometry" time="0.1" status="run"/>
</testsuite>
