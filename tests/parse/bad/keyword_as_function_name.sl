color normal(float a)
{
    return color(a);
}
