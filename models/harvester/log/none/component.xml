<!-- No log: the machine alone, with exactly the counts of the paper's Table 1 as far as
     they are consistent (README.md). -->
<component name="log">
</component>
